"""Imported before anything imports nhfmu or numpy (the build puts this file into the FMU's
resources next to the slave script and ``nhfmu_build.json``).

``prepare_imports``: in a host whose Python lacks one of the third-party modules the FMU's copy of
nhfmu imports (``modules`` in ``nhfmu_build.json``: numpy, scipy; the embedded interpreter of a C
tool uses the base installation), fall back to the building machine's site-packages, when the
Python version is the building one's. If a module is still missing, raise
``nhfmu.errors.FmuEnvironmentError`` with one line naming every missing module, the Python the FMU
needs and the fix.

``instantiate``: what the FMU's binary (``fmu_shim.c``) calls for each instance, with the resources
folder on ``sys.path`` for the call: the slave module is imported once per process and its class
reused, so an instance costs no new class and leaves ``sys.path`` as it was.
"""

import importlib
import json
import os
import sys

_checked = set()  # resources folders whose environment was checked in this process
_classes = {}  # slave module name -> its slave class


def read_config(folder):
    path = os.path.join(folder, "nhfmu_build.json")
    if not os.path.isfile(path):
        return {}
    with open(path) as fh:
        return json.load(fh)


def missing_modules(names):
    """[(name, why)] of the modules in ``names`` that do not import."""
    missing = []
    for name in names:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            missing.append((name, f"{type(exc).__name__}: {exc}"))
    return missing


def environment_message(config, missing):
    """One line: the missing modules, the Python the FMU needs, the fix."""
    built = ".".join(str(v) for v in config.get("python", sys.version_info[:2]))
    running = ".".join(str(v) for v in sys.version_info[:3])
    requirements = config.get("requirements", {})
    wanted = " ".join(
        f"{name}=={requirements[name]}" if name in requirements else name
        for name in config.get("modules", [name for name, _ in missing])
    )
    built_exe = config.get("python_executable", f"python{built}")
    exe = sys.executable
    runner = exe if os.path.basename(exe or "").startswith("python") else built_exe
    same = tuple(sys.version_info[:2]) == tuple(config.get("python", sys.version_info[:2]))
    fix = f"`{runner} -m pip install {wanted}`"
    if not same:
        fix = f"run the FMU from Python {built} (it was built with {built_exe}) or {fix}"
    names = ", ".join(f"{name} ({why})" for name, why in missing)
    return (
        f"{config.get('model_identifier', 'this FMU')} cannot start: Python {running} "
        f"({exe or 'embedded'}) lacks {names}; the FMU needs Python {built} with {wanted}; "
        f"fix: {fix}"
    )


def prepare_imports(folder=None):
    if folder is None:
        folder = os.path.dirname(os.path.abspath(__file__))
    if folder in _checked:
        return
    config = read_config(folder)
    needed = config.get("modules", ["numpy", "scipy"])
    if tuple(sys.version_info[:2]) == tuple(config.get("python", sys.version_info[:2])):
        import importlib.util

        if any(importlib.util.find_spec(name) is None for name in needed):
            for site in config.get("site_packages", []):
                if site not in sys.path and os.path.isdir(site):
                    sys.path.append(site)
    missing = missing_modules(needed)
    if missing:
        raise _environment_error(environment_message(config, missing))
    _checked.add(folder)


def _environment_error(message):
    try:
        from nhfmu.errors import FmuEnvironmentError
    except SyntaxError:  # a Python older than nhfmu's oldest (3.10) cannot even read nhfmu
        return ImportError(message)
    return FmuEnvironmentError(message)


def slave_class(folder):
    """The slave class of the FMU whose resources are ``folder`` (its module imported once)."""
    with open(os.path.join(folder, "slavemodule.txt")) as fh:
        module_name = fh.read().strip()
    cls = _classes.get(module_name)
    if cls is None:
        from pythonfmu import Fmi2Slave

        module = importlib.import_module(module_name)
        found = [
            obj
            for obj in vars(module).values()
            if isinstance(obj, type)
            and issubclass(obj, Fmi2Slave)
            and obj.__module__ == module_name
        ]
        if len(found) != 1:
            raise TypeError(f"{module_name} defines {len(found)} slave classes, expected one")
        cls = _classes[module_name] = found[0]
    return cls


def instantiate(folder, instance_name, visible):
    prepare_imports(folder)
    return slave_class(folder)(instance_name=instance_name, resources=folder, visible=visible)


prepare_imports()
