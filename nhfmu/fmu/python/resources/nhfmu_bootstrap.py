"""Imported before anything imports nhfmu or numpy (the build puts this file into the FMU's
resources next to the slave script and ``nhfmu_build.json``).

``prepare_imports``: in a host whose Python lacks one of the third-party modules the FMU's copy of
nhfmu imports (``modules`` in ``nhfmu_build.json``: numpy, scipy; the embedded interpreter of a C
tool uses the base installation), fall back to the building machine's site-packages, when the
Python version is the building one's. If a module is still missing, raise
``nhfmu.errors.FmuEnvironmentError`` with one line naming every missing module, the Python the FMU
needs and the fix.

``runtime_package``: the FMU's own copy of nhfmu, imported under the private name the build gave it
(``package`` in ``nhfmu_build.json``, from a digest of the copy's sources). In a Python host the
copy must neither stand in for the host's nhfmu (fmpy deletes the extracted FMU after a run, and
the host's next ``import nhfmu`` would find a package whose files are gone) nor the host's nhfmu
for it (the FMU runs the code it carries).

``instantiate``: what the FMU's binary (``fmu_shim.c``) calls for each instance, with the resources
folder on ``sys.path`` for the call: the slave module is imported once per process and build and its
class reused, so an instance costs no new class and leaves ``sys.path`` as it was.
"""

import importlib
import importlib.util
import json
import os
import sys

_checked = set()  # resources folders whose environment was checked in this process
_classes = {}  # (runtime package, slave module name) -> its slave class
#: the modules of its copy of nhfmu that an FMU runs, all imported when the copy is first loaded,
#: while its folder exists: fmpy deletes an extracted FMU after the run, and a later FMU of the same
#: build (the driven column after the column) may need a module the first one did not
PACKAGE_MODULES = (
    "errors",
    "physics.parameters",
    "physics.model",
    "physics.dynamics",
    "physics.driven",
    "fmu.variables",
    "fmu.core.integrator",
    "fmu.stepping.restarts",
    "fmu.stepping.reference_stepper",
    "fmu.stepping.compiled_stepper",
    "fmu.stepping.driven_stepper",
    "fmu.python.fmu_state",
    "fmu.python.lifecycle",
    "fmu.python.variable_access",
    "fmu.python.slave",
)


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
        if any(importlib.util.find_spec(name) is None for name in needed):
            for site in config.get("site_packages", []):
                if site not in sys.path and os.path.isdir(site):
                    sys.path.append(site)
    missing = missing_modules(needed)
    if missing:
        raise _environment_error(environment_message(config, missing), folder)
    _checked.add(folder)


def _environment_error(message, folder):
    try:
        errors = importlib.import_module(f"{_register_package(folder)}.errors")
    except SyntaxError:  # a Python older than nhfmu's oldest (3.10) cannot even read nhfmu
        return ImportError(message)
    return errors.FmuEnvironmentError(message)


def _register_package(folder):
    """The name of the copy of nhfmu in ``folder``, its package module imported (light: nhfmu's
    ``__init__`` loads its names on first use); "nhfmu" where ``folder`` holds no copy (the build
    importing a slave script from the library)."""
    name = read_config(folder).get("package")
    if name is None:
        return "nhfmu"
    if name not in sys.modules:
        home = os.path.join(folder, "nhfmu")
        _import_file(name, os.path.join(home, "__init__.py"), submodule_search_locations=[home])
    return name


def _import_file(name, path, **spec_options):
    """The module (or package) of the file ``path`` imported as ``name`` (in ``sys.modules``
    unless it fails)."""
    spec = importlib.util.spec_from_file_location(name, path, **spec_options)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def runtime_module(script, module):
    """``module`` (e.g. "fmu.python.slave") of the copy of nhfmu beside the slave script ``script``
    (its ``__file__``)."""
    package = runtime_package(os.path.dirname(os.path.abspath(script)))
    return importlib.import_module(f"{package}.{module}")


def runtime_package(folder):
    """The name under which the FMU whose resources are ``folder`` imports its copy of nhfmu,
    every module of ``PACKAGE_MODULES`` imported."""
    name = _register_package(folder)
    if name != "nhfmu":
        try:
            for module in PACKAGE_MODULES:
                importlib.import_module(f"{name}.{module}")
        except BaseException:  # a copy half imported is no copy: the next instance tries again
            for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
                del sys.modules[key]
            raise
    return name


def _slave_module(folder, module_name, package):
    """The slave script of ``folder``: imported from its file under a name private to the build
    (the FMU runs its own script, also in a process that imported the library's one)."""
    if package == "nhfmu":
        return importlib.import_module(module_name)
    name = f"{package}_{module_name}"
    module = sys.modules.get(name)
    return module or _import_file(name, os.path.join(folder, f"{module_name}.py"))


def slave_class(folder):
    """The slave class of the FMU whose resources are ``folder`` (its module imported once per
    build)."""
    with open(os.path.join(folder, "slavemodule.txt")) as fh:
        module_name = fh.read().strip()
    package = runtime_package(folder)
    cls = _classes.get((package, module_name))
    if cls is None:
        from pythonfmu import Fmi2Slave

        module = _slave_module(folder, module_name, package)
        found = [
            obj
            for obj in vars(module).values()
            if isinstance(obj, type)
            and issubclass(obj, Fmi2Slave)
            and obj.__module__ == module.__name__
        ]
        if len(found) != 1:
            raise TypeError(f"{module_name} defines {len(found)} slave classes, expected one")
        cls = _classes[(package, module_name)] = found[0]
    return cls


def instantiate(folder, instance_name, visible):
    prepare_imports(folder)
    return slave_class(folder)(instance_name=instance_name, resources=folder, visible=visible)


prepare_imports()
