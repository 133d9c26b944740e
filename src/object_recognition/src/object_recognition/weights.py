"""The backbones' weights: the file a PyPI wheel ships, read as tensors only, checked against the network, loaded.

Weights are read with torch.load(..., weights_only=True): nothing is unpickled, so a weights file cannot run code,
and nothing is downloaded. A file that is not a state dict of tensors fitting the network is a ValueError of one
line naming the file.
"""

from __future__ import annotations

import hashlib
import importlib.util
import re
import warnings
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from object_recognition.networks import network

if TYPE_CHECKING:
    from object_recognition.backbone import BackboneSpec


def packaged_weights(spec: BackboneSpec) -> Path:
    """The weights file that ships in a PyPI package for a backbone; FileNotFoundError when it is not installed."""
    if spec.package is None:
        raise ValueError(
            f"backbone {spec.name!r} ships no weights: pass weights=<file> (torchvision state dict layout)"
        )
    found = importlib.util.find_spec(spec.package)  # locates the package without running its code
    if found is None or not found.submodule_search_locations:
        raise FileNotFoundError(f"weights package {spec.pypi} is not installed (run make setup)")
    path = Path(next(iter(found.submodule_search_locations))) / spec.weights_file
    if not path.is_file():
        raise FileNotFoundError(f"{path}: weights file missing from package {spec.pypi} (reinstall it: make setup)")
    return path


def file_sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def load_state_dict(path: str | Path) -> dict[str, Any]:
    """A state dict of tensors from path, read with weights_only=True (no code is unpickled).

    FileNotFoundError when path is missing; ValueError (one line, naming the file) when it is not a readable
    torch file or not a flat mapping of names to tensors. A checkpoint {"state_dict": {...}} is unwrapped."""
    import pickle

    import torch

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"weights file {path} not found")
    try:
        with warnings.catch_warnings():  # e.g. "pickle protocol 4": the refusal below says what matters
            warnings.simplefilter("ignore")
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        raise ValueError(
            f"weights file {path}: holds Python objects other than tensors, which are never unpickled ({_why(e)})"
        ) from None
    except (RuntimeError, EOFError, OSError, ValueError, zipfile.BadZipFile, KeyError, AttributeError) as e:
        raise ValueError(f"weights file {path}: unreadable or truncated torch file ({_why(e)})") from None
    if isinstance(obj, dict) and isinstance(obj.get("state_dict"), dict):
        obj = obj["state_dict"]
    if not isinstance(obj, dict) or not obj:
        raise ValueError(f"weights file {path}: expected a state dict (name -> tensor), got {type(obj).__name__}")
    bad = [k for k, v in obj.items() if not isinstance(k, str) or not isinstance(v, torch.Tensor)]
    if bad:
        raise ValueError(f"weights file {path}: not a state dict of tensors (entry {bad[0]!r} is not a tensor)")
    return obj


def _why(e: BaseException) -> str:
    """The gist of a torch.load error, on one line."""
    text = " ".join(str(e).split()).split(" Check the documentation")[0]
    m = re.search(r"WeightsUnpickler error:\s*(.*?)(?:\. |$)", text)
    return (m.group(1) if m else text or type(e).__name__)[:160]


def _check_state_dict(
    name: str, path: Path, sd: dict, expected: dict, head_keys: Sequence[str], ignore_prefixes=()
) -> bool:
    """Check sd's keys and shapes against expected (a module's state dict); True when the head keys are present."""
    sd_keys = {k for k in sd if not k.startswith(tuple(ignore_prefixes))} if ignore_prefixes else set(sd)
    has_head = any(k in sd_keys for k in head_keys)
    want = {k for k in expected if has_head or k not in head_keys}
    optional = {k for k in want if k.endswith("num_batches_tracked")}  # unused at inference; older files lack it
    missing = sorted(want - sd_keys - optional)
    unexpected = sorted(sd_keys - want)
    if missing or unexpected:
        what = []
        if missing:
            what.append(f"{len(missing)} missing key(s), first {missing[0]!r}")
        if unexpected:
            what.append(f"{len(unexpected)} unexpected key(s), first {unexpected[0]!r}")
        raise ValueError(f"weights file {path}: does not fit {name}: {'; '.join(what)}")
    for k in sorted(sd_keys):
        if tuple(sd[k].shape) != tuple(expected[k].shape):
            got, need = tuple(sd[k].shape), tuple(expected[k].shape)
            raise ValueError(f"weights file {path}: {k!r} has shape {got}, {name} needs {need}")
    for k in sd_keys:
        if sd[k].is_floating_point() and not bool(sd[k].isfinite().all()):
            raise ValueError(f"weights file {path}: {k!r} holds NaN or infinite values")
    return has_head


# ----------------------------------------------------------------------------------------------------------------
# The networks, by hand in the key layout of their reference implementations (torch is imported lazily)


def load_module(name: str, weights: str | Path):
    """The eager module of backbone name with the weights of file weights loaded (strict), in eval mode.

    Returns (module, has_imagenet_head). Errors name the file."""
    import torch

    net = network(name)
    path = Path(weights)
    sd = load_state_dict(path)
    ignore = net.ignore_prefixes
    has_head = _check_state_dict(name, path, sd, net.module(head=True).state_dict(), net.head_keys, ignore)
    model = net.module(head=has_head)
    sd = {k: v for k, v in sd.items() if not k.startswith(tuple(ignore))} if ignore else dict(sd)
    for k, v in model.state_dict().items():  # fill the optional counters an older file may lack
        if k.endswith("num_batches_tracked") and k not in sd:
            sd[k] = torch.zeros_like(v)
    model.load_state_dict(sd, strict=True)
    return model.eval(), has_head
