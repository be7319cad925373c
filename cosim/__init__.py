"""Co-simulation scenarios of the paper, driven through the built FMUs with fmpy (one script each)."""
