"""Checkpoint files that carry no code: tensors and plain data only.

Every checkpoint atr-tamp writes (a run's ``checkpoint.pt``, a policy's ``policy.pt``)
holds only what ``torch.load(..., weights_only=True)`` accepts: tensors, and dicts,
lists, tuples, strings, numbers, booleans and ``None``. :func:`save_checkpoint` turns
numpy arrays into tensors on the way (a state's loader takes either: ``np.asarray`` of
a CPU tensor is the array) and refuses anything else, naming where it sits, so a
checkpoint that the safe loader would refuse is never written.

:func:`load_checkpoint` reads with the safe loader only. Checkpoints written before
this format also held numpy arrays and ``TaskVectorLayout`` objects; they are read by
the same restricted unpickler with exactly those classes allowed (building an array or
a layout from its saved fields runs no code of the file's choosing), and their layouts
come back as plain data. A file that asks for any other class or function is refused
without running it.
"""

from __future__ import annotations

import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from atr_tamp.files import atomic_write

#: The plain (non-tensor) types a checkpoint may hold.
PLAIN_TYPES = (str, int, float, bool, type(None))


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read, is refused, or is not what was asked for."""


def storable(value: Any, where: str = "the checkpoint") -> Any:
    """Return ``value`` with numpy arrays as tensors and numpy scalars as Python numbers.

    Raises:
        TypeError: Naming the key path of the first value that is neither a tensor nor
            plain data.
    """
    if isinstance(value, torch.Tensor) or isinstance(value, PLAIN_TYPES):
        return value
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value).copy())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        for key in value:
            if not isinstance(key, PLAIN_TYPES):
                raise TypeError(f"{where}: key {key!r} is not a string or number")
        items = {key: storable(item, f"{where}[{key!r}]") for key, item in value.items()}
        if all(items[key] is item for key, item in value.items()) and isinstance(value, dict):
            return value  # a module's state_dict keeps its type and ``_metadata``
        return items
    if isinstance(value, (list, tuple)):
        items = [storable(item, f"{where}[{k}]") for k, item in enumerate(value)]
        return items if isinstance(value, list) else tuple(items)
    raise TypeError(f"{where} is a {type(value).__module__}.{type(value).__qualname__}; a "
                    f"checkpoint holds only tensors, arrays and plain data")


def as_array(value: Any) -> np.ndarray:
    """Return a saved array (a tensor from a checkpoint, or an array) as a numpy array."""
    return value.numpy() if isinstance(value, torch.Tensor) else np.asarray(value)


def save_checkpoint(state: Any, path: str | Path) -> Path:
    """Write ``state`` (see :func:`storable`) to ``path`` atomically with ``torch.save``."""
    data = storable(state)
    return atomic_write(path, lambda stream: torch.save(data, stream))


def _legacy_globals() -> list[Any]:
    """Return the classes and functions a checkpoint of the earlier format needs."""
    from numpy._core import multiarray

    from atr_tamp.scene_graph import TaskVectorLayout

    # An array's dtype is rebuilt as an instance of its class (numpy.dtypes.Float32DType).
    dtypes = [type(np.dtype(name)) for name in ("bool", "int8", "int16", "int32", "int64",
                                                  "uint8", "uint16", "uint32", "uint64",
                                                  "float16", "float32", "float64")]
    return [np.ndarray, np.dtype, *dtypes, TaskVectorLayout,
            (multiarray._reconstruct, "numpy._core.multiarray._reconstruct"),
            (multiarray._reconstruct, "numpy.core.multiarray._reconstruct")]


def _legacy_names() -> set[str]:
    names = set()
    for entry in _legacy_globals():
        if isinstance(entry, tuple):
            names.add(entry[1])
        else:
            names.add(f"{entry.__module__}.{entry.__qualname__}")
    return names


def _plain_layouts(value: Any) -> Any:
    """Return ``value`` with every ``TaskVectorLayout`` replaced by its plain form."""
    from atr_tamp.scene_graph import TaskVectorLayout

    if isinstance(value, TaskVectorLayout):
        return value.to_dict()
    if isinstance(value, dict):
        return {key: _plain_layouts(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_plain_layouts(item) for item in value]
    if isinstance(value, tuple):
        return tuple(_plain_layouts(item) for item in value)
    return value


def _unreadable(path: Path, error: BaseException) -> CheckpointError:
    reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    return CheckpointError(f"{path}: not a readable checkpoint (truncated, corrupt or not a "
                           f"torch file: {reason})")


def _load_legacy(path: Path) -> Any:
    """Read a checkpoint of the earlier format, or refuse one that needs other globals."""
    try:
        wanted = set(torch.serialization.get_unsafe_globals_in_checkpoint(path))
    except Exception as error:  # a file the scanner cannot read is not a checkpoint
        raise _unreadable(path, error) from error
    foreign = sorted(wanted - _legacy_names())
    if foreign:
        raise CheckpointError(
            f"{path}: refused: loading it would call {', '.join(foreign)}, which no "
            f"atr-tamp checkpoint holds (a crafted or foreign file); nothing in it was run")
    with torch.serialization.safe_globals(_legacy_globals()):
        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, TypeError,
                AttributeError) as error:
            raise _unreadable(path, error) from error
    return _plain_layouts(data)


def load_checkpoint(path: str | Path, required: tuple[str, ...] = ()) -> dict[str, Any]:
    """Read a checkpoint with the safe loader and return its top-level mapping.

    Args:
        path: The file.
        required: Keys the mapping must have.

    Raises:
        FileNotFoundError: If ``path`` does not exist.
        CheckpointError: If the file is truncated, corrupt or not a torch file; if it
            asks to run code (any class or function beyond tensors and plain data, and
            the numpy arrays and layouts of earlier checkpoints); or if it is not a
            mapping with the ``required`` keys. The message names the file.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    if path.is_dir():
        raise CheckpointError(f"{path}: is a folder, not a checkpoint file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        if "weights_only" not in str(error):
            raise _unreadable(path, error) from error
        data = _load_legacy(path)
    except (RuntimeError, EOFError, ValueError, TypeError, AttributeError, KeyError,
            IndexError, zipfile.BadZipFile, UnicodeDecodeError) as error:
        raise _unreadable(path, error) from error
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: not an atr-tamp checkpoint (it holds a "
                              f"{type(data).__name__}, not a mapping)")
    missing = [key for key in required if key not in data]
    if missing:
        raise CheckpointError(f"{path}: not an atr-tamp checkpoint of this kind (no "
                              f"{', '.join(missing)})")
    return data


__all__ = ["CheckpointError", "as_array", "load_checkpoint", "save_checkpoint", "storable"]
