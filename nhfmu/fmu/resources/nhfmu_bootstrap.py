"""Imported by the slave scripts before anything imports nhfmu or numpy (the build puts this file
into the FMU's resources next to them and ``nhfmu_build.json``).

In a host whose Python lacks one of the third-party modules nhfmu imports (``modules`` in
``nhfmu_build.json``: numpy, scipy, threadpoolctl) (the embedded interpreter of a C tool uses the
base installation), fall back to the building machine's site-packages, when the Python version is
the building one's."""

import json
import os
import sys


def prepare_imports(folder=None):
    if folder is None:
        folder = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(folder, "nhfmu_build.json")
    config = {}
    if os.path.isfile(path):
        with open(path) as fh:
            config = json.load(fh)
    if tuple(sys.version_info[:2]) != tuple(config.get("python", sys.version_info[:2])):
        return
    import importlib.util

    needed = config.get("modules", ["numpy", "scipy"])
    if any(importlib.util.find_spec(name) is None for name in needed):
        for site in config.get("site_packages", []):
            if site not in sys.path and os.path.isdir(site):
                sys.path.append(site)


prepare_imports()
