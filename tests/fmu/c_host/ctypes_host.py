"""The smallest Python host of an FMU: the standard library only (ctypes), for interpreters that
lack fmpy, numpy and scipy (run with -I -S). Loads the binary of an unzipped FMU, calls
fmi2Instantiate and prints {"instantiated": bool, "messages": [[status, category, text], ...]} as
JSON.

    python -I -S ctypes_host.py <unzipped-fmu-dir> <modelIdentifier> <guid>
"""

import ctypes
import json
import sys

folder, identifier, guid = sys.argv[1:4]
lib = ctypes.CDLL(f"{folder}/binaries/linux64/{identifier}.so")
messages = []
LOGGER = ctypes.CFUNCTYPE(
    None,
    ctypes.c_void_p,
    ctypes.c_char_p,
    ctypes.c_int,
    ctypes.c_char_p,
    ctypes.c_char_p,
)


def log(env, name, status, category, message):
    messages.append([status, (category or b"").decode(), (message or b"").decode()])


class Callbacks(ctypes.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ctypes.c_void_p),
        ("freeMemory", ctypes.c_void_p),
        ("stepFinished", ctypes.c_void_p),
        ("componentEnvironment", ctypes.c_void_p),
    ]


libc = ctypes.CDLL(None)
callbacks = Callbacks(
    LOGGER(log),
    ctypes.cast(libc.calloc, ctypes.c_void_p),
    ctypes.cast(libc.free, ctypes.c_void_p),
    None,
    None,
)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [
    ctypes.c_char_p,
    ctypes.c_int,
    ctypes.c_char_p,
    ctypes.c_char_p,
    ctypes.c_void_p,
    ctypes.c_int,
    ctypes.c_int,
]
component = lib.fmi2Instantiate(
    b"ctypes_host",
    1,  # fmi2CoSimulation
    guid.encode(),
    f"file://{folder}/resources".encode(),
    ctypes.byref(callbacks),
    0,
    0,
)
print(json.dumps({"instantiated": bool(component), "messages": messages}))
