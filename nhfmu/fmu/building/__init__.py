"""The one build pipeline every FMU of the project passes through: a model record
(``record.ModelRecord``: what the FMU is) and a build context computed once from it
(``record.BuildContext``: N, FMI version, variables, GUID, platforms) go through five steps,
each a function of ``pipeline``: generate, describe, compile, document, archive.

``compiler`` compiles C for the host and, with ``platforms``, for every other platform (and the
column's core for ctypes); ``fmi_xml`` writes the XML a native FMU carries, ``variable_table`` its
``model_variables.c``; ``pythonfmu`` holds what a pythonfmu FMU's steps do (its package staged,
pythonfmu's archive, nhfmu's C layer, the compiled core). The records themselves live
with their models: ``nhfmu.fmu.native.builder`` (the native column, the LQR controller) and
``nhfmu.fmu.python.fmus`` (the pythonfmu column, the driven column)."""
