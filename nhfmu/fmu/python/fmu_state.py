"""The pythonfmu slaves' FMU state as bytes (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate): a
header naming the format and its version, a pickle of the slave's state with the C layer's flags,
and a CRC-32 trailer. Only the classes a state holds unpickle (``StateUnpickler``): a crafted
state cannot run code in the host."""

from __future__ import annotations

import io
import pickle
import zlib

from ...physics.parameters import Parameters

#: the start of a serialized FMU state (fmi2SerializeFMUstate): the format's name and version
#: (2: the CRC-32 trailer; 3: the C layer's terminated flag and last successful time)
STATE_MAGIC = b"NHFMU-STATE\x00\x03"
#: the bytes of the trailer of a serialized state: zlib's CRC-32 of all bytes before it
CHECKSUM_SIZE = 4
#: the keys of the slave's part of a state (``ModelSlave._get_fmu_state``)
SLAVE_STATE_KEYS = frozenset({"model", "values", "pending", "mode", "failed", "dirty", "sim"})
#: the FMU's modes (``ModelSlave._mode``)
MODES = ("instantiated", "initialization", "step", "terminated")
#: the keys of the serialized payload: the slave's state and the C layer's flags
_PAYLOAD_KEYS = ("slave", "terminated", "last_successful_time")
#: the numpy globals a pickled ndarray or dtype names (numpy 2 and 1)
_NUMPY_GLOBALS = frozenset(
    {
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "_reconstruct"),
    }
)


def _state_classes() -> dict:
    """(module, qualified name) -> class of what a state contains, from the classes' own modules:
    under the private package name the FMU imports its copy of nhfmu as."""
    from ..stepping import compiled_stepper, driven_stepper, reference_stepper

    classes = (
        reference_stepper.ReferenceState,
        compiled_stepper.CompiledState,
        driven_stepper.InputHold,
        Parameters,
    )
    return {(c.__module__, c.__qualname__): c for c in classes}


class StateUnpickler(pickle.Unpickler):
    """Unpickles only the classes an FMU state holds (the Python docs' "Restricting Globals")."""

    classes: dict = {}

    def find_class(self, module, name):
        if not StateUnpickler.classes:
            StateUnpickler.classes = _state_classes()
        cls = self.classes.get((module, name))
        if cls is not None:
            return cls
        if (module, name) in _NUMPY_GLOBALS:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"{module}.{name} is not part of an FMU state")


def is_slave_state(state, model: str, n_values: int) -> bool:
    """Whether ``state`` is the slave part of a state of ``model`` with ``n_values`` variables
    (any stepping path)."""
    return (
        isinstance(state, dict)
        and state.keys() == SLAVE_STATE_KEYS
        and state["model"] == model
        and isinstance(state["values"], list)
        and len(state["values"]) == n_values
        and isinstance(state["pending"], dict)
        and state["mode"] in MODES
    )


def state_to_bytes(state, terminated: bool, last_successful_time: float) -> bytes:
    """The bytes of the slave's ``state`` with the C layer's flags (the FMU terminated, its last
    successful time; resources/fmu_shim.c)."""
    payload = {
        "slave": state,
        "terminated": bool(terminated),
        "last_successful_time": float(last_successful_time),
    }
    data = STATE_MAGIC + pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
    return data + zlib.crc32(data).to_bytes(CHECKSUM_SIZE, "little")


def state_from_bytes(data, model: str, n_values: int) -> tuple[list | None, str]:
    """([the slave's state, terminated, last successful time], "") of ``state_to_bytes``'s bytes
    for ``model``; (None, why) for anything else (a flipped bit, a cut, another model)."""
    if not isinstance(data, bytes) or not data.startswith(STATE_MAGIC):
        return None, f"no {STATE_MAGIC[:-2].decode()} header of version {STATE_MAGIC[-1]}"
    if len(data) < len(STATE_MAGIC) + CHECKSUM_SIZE or zlib.crc32(
        data[:-CHECKSUM_SIZE]
    ) != int.from_bytes(data[-CHECKSUM_SIZE:], "little"):
        return None, "its CRC-32 does not match: corrupted or truncated"
    try:
        payload = StateUnpickler(io.BytesIO(data[len(STATE_MAGIC) : -CHECKSUM_SIZE])).load()
    except Exception as exc:  # noqa: BLE001 - any malformed pickle is a refusal
        return None, f"{type(exc).__name__}: {exc}"
    if (
        isinstance(payload, dict)
        and payload.keys() == set(_PAYLOAD_KEYS)
        and isinstance(payload["terminated"], bool)
        and isinstance(payload["last_successful_time"], float)
        and is_slave_state(payload["slave"], model, n_values)
    ):
        return [payload[k] for k in _PAYLOAD_KEYS], ""
    return None, f"not a state of {model}"


__all__ = [
    "CHECKSUM_SIZE",
    "MODES",
    "SLAVE_STATE_KEYS",
    "STATE_MAGIC",
    "StateUnpickler",
    "is_slave_state",
    "state_from_bytes",
    "state_to_bytes",
]
