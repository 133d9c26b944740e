"""Procedural, tileable textures for the simulated scenes, and the on-disk cache pybullet loads them from.

Every texture is periodic (it tiles without seams, so one image can cover a whole wall in metric repeats) and
low-frequency: TinyRenderer samples nearest-texel without mipmaps, so fine detail would alias into noise that
changes with the view. Contrast is kept moderate so that a graph segmentation still finds objects as wholes.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

# name -> metres per texture repeat on a box face; None stretches the image once over each face.
TEXTURE_PERIODS: dict[str, float | None] = {
    "wood": 0.8,
    "parquet": 1.0,
    "linoleum": 1.0,
    "carpet": 0.5,
    "fabric": 0.4,
    "plaster": 1.0,
    "metal": 0.5,
    "cardboard": 0.5,
    "leaves": 0.3,
    "books": None,
    "screen": None,
    "sky": None,
    "painting": None,
}
TEXTURES = frozenset(TEXTURE_PERIODS)

_SIZE = 128
_VERSION = 1  # bump when a generator changes, so stale cached PNGs are not reused


def cache_dir() -> Path:
    """Where generated textures and meshes live ($APES_SIM_CACHE, else a per-user folder in the temp dir)."""
    env = os.environ.get("APES_SIM_CACHE")
    path = Path(env) if env else Path(tempfile.gettempdir()) / f"apes_sim_cache_{os.getuid()}"
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_cached(name: str, suffix: str, data: bytes) -> Path:
    """Store data under a content-addressed name (atomic, so concurrent processes never read half a file)."""
    digest = hashlib.sha1(data).hexdigest()[:16]
    path = cache_dir() / f"{name}_{digest}{suffix}"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=suffix)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    return path


def _smooth_noise(
    rng: np.random.Generator, shape: tuple[int, int], cycles: float, cycles_u: float | None = None
) -> np.ndarray:
    """Periodic noise in [-1, 1] with features about `cycles` per image height (and cycles_u per width, default
    the same), made by low-passing white noise in the Fourier domain so it tiles exactly."""
    h, w = shape
    white = rng.standard_normal(shape)
    fy = np.fft.fftfreq(h)[:, None] * h / cycles
    fx = np.fft.fftfreq(w)[None, :] * w / (cycles if cycles_u is None else cycles_u)
    spectrum = np.fft.fft2(white) * np.exp(-(fx**2 + fy**2) / 2.0)
    out = np.real(np.fft.ifft2(spectrum))
    out -= out.mean()
    return out / (np.abs(out).max() + 1e-12)


def _wood(rng: np.random.Generator, size: int, plank_rows: int = 1) -> np.ndarray:
    """Brightness factors of wood grain running along u (image x); plank_rows > 1 gives parquet boards."""
    y = np.arange(size)[:, None] / size
    warp = _smooth_noise(rng, (size, size), 3.0)
    grain = np.sin(2.0 * np.pi * (6 * y + 0.25 * warp))
    if plank_rows == 1:
        return 1.0 + 0.06 * grain + 0.04 * _smooth_noise(rng, (size, size), 8.0)
    # Parquet stays faint: strong board contrast splits a floor into planks for a graph segmentation.
    tone = 1.0 + 0.03 * grain + 0.02 * _smooth_noise(rng, (size, size), 8.0)
    row = (np.arange(size) * plank_rows // size)[:, None]
    # Boards differ slightly in shade and are staggered, with a darker joint at every board edge.
    x = np.arange(size)[None, :]
    shifted = x + (row % 2) * (size // 2)
    shade = 1.0 + 0.025 * rng.uniform(-1, 1, size=(plank_rows, 2))
    tone = tone * shade[row, ((shifted % size) >= size // 2).astype(int)]
    joint = ((np.arange(size) % (size // plank_rows)) < 2)[:, None] | (shifted % (size // 2) < 2)
    tone = np.where(joint, tone * 0.94, tone)
    return tone


def _books(rng: np.random.Generator, rgb: np.ndarray, size: int) -> np.ndarray:
    """Book spines: vertical bands of muted shades around the given colour, with a few lighter labels."""
    img = np.empty((size, size, 3))
    x = 0
    while x < size:
        width = int(rng.integers(5, 12))
        shade = rgb * rng.uniform(0.75, 1.15) + rng.uniform(-0.05, 0.05, size=3)
        top = int(rng.integers(0, size // 6))  # books differ in height; the gap shows the shelf's back
        img[:, x : x + width] = shade
        img[:top, x : x + width] = rgb * 0.45
        img[size // 3 : size // 3 + 6, x + 1 : x + width - 1] = np.clip(shade + 0.15, 0, 1)
        x += width
    return img


def generate_texture(kind: str, rgb, seed: int | tuple[int, ...], size: int = _SIZE) -> np.ndarray:
    """An RGB uint8 image (size, size, 3) of texture `kind` around base colour rgb (in [0, 1]), fixed by seed
    (one non-negative integer or a tuple of them)."""
    if kind not in TEXTURES:
        raise ValueError(f"unknown texture {kind!r} (known: {', '.join(sorted(TEXTURES))})")
    seeds = list(seed) if isinstance(seed, tuple | list) else [seed]
    rng = np.random.default_rng([*seeds, _VERSION, sorted(TEXTURES).index(kind)])
    base = np.asarray(rgb, dtype=float).reshape(1, 1, 3)
    shape = (size, size)
    if kind == "books":
        img = _books(rng, base[0, 0], size)
    elif kind == "screen":
        # A lit desktop: a vertical gradient with a pale window block, so screens are not uniform black.
        y = np.linspace(0.0, 1.0, size)[:, None, None]
        img = base * (1.2 - 0.4 * y) + np.zeros((1, size, 1))
        img[size // 5 : size // 2, size // 6 : size // 2] = np.clip(base[0, 0] * 0.5 + 0.45, 0, 1)
    elif kind == "sky":
        y = np.linspace(0.0, 1.0, size)[:, None, None]
        img = base * (1.1 - 0.25 * y) + 0.03 * _smooth_noise(rng, shape, 2.0)[..., None]
    elif kind == "painting":
        blobs = np.stack([_smooth_noise(rng, shape, 2.0) for _ in range(3)], axis=-1)
        img = base * 0.8 + 0.25 * blobs
    else:
        if kind == "wood":
            tone = _wood(rng, size)
        elif kind == "parquet":
            tone = _wood(rng, size, plank_rows=8)
        elif kind == "fabric":
            checker = ((np.arange(size)[:, None] // 4 + np.arange(size)[None, :] // 4) % 2) * 2.0 - 1.0
            tone = 1.0 + 0.06 * _smooth_noise(rng, shape, 4.0) + 0.025 * checker
        elif kind == "carpet":
            tone = 1.0 + 0.07 * _smooth_noise(rng, shape, 12.0)
        elif kind == "linoleum":
            tone = 1.0 + 0.04 * _smooth_noise(rng, shape, 3.0) + 0.03 * _smooth_noise(rng, shape, 16.0)
        elif kind == "plaster":
            tone = 1.0 + 0.03 * _smooth_noise(rng, shape, 4.0)
        elif kind == "metal":
            tone = 1.0 + 0.05 * _smooth_noise(rng, shape, 16.0, cycles_u=1.0)  # brushed along u
        elif kind == "cardboard":
            tone = 1.0 + 0.05 * _smooth_noise(rng, shape, 6.0)
            tone[size // 2 - 3 : size // 2 + 3, :] *= 1.08  # a strip of tape
        else:  # leaves
            tone = 1.0 + 0.18 * _smooth_noise(rng, shape, 6.0)
        img = base * tone[..., None]
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def texture_file(kind: str, rgb, seed: int | tuple[int, ...]) -> Path:
    """A PNG of generate_texture(kind, rgb, seed) in the cache, written once."""
    img = generate_texture(kind, rgb, seed)
    ok, png = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError(f"could not encode texture {kind!r}")
    return write_cached(f"tex_{kind}", ".png", png.tobytes())
