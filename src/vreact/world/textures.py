"""Procedural textures (numpy, deterministic from a generator) for floors, walls and furniture.

Every function returns an ``(n, n, 3)`` uint8 image. They are small on purpose (64-128 px):
software rendering samples them at every pixel.
"""

from __future__ import annotations

import numpy as np


def _clip(img: np.ndarray) -> np.ndarray:
    return np.clip(img, 0, 255).astype(np.uint8)


def random_color(rng: np.random.Generator, lo: float = 0.15, hi: float = 0.9) -> np.ndarray:
    """An RGB colour in [0, 1]^3 with each channel in [lo, hi]."""
    return rng.uniform(lo, hi, size=3)


def wood(rng: np.random.Generator, n: int = 128, planks: int = 4) -> np.ndarray:
    """Wood planks: per-plank tone, sinusoidal grain and dark seams."""
    base = np.array([0.55, 0.36, 0.2]) * rng.uniform(0.6, 1.3) * 255
    y, x = np.mgrid[0:n, 0:n] / n
    img = np.zeros((n, n, 3))
    plank = np.floor(y * planks).astype(int)
    tone = rng.uniform(0.8, 1.15, size=planks)[plank]
    freq = rng.uniform(20, 45)
    phase = rng.uniform(0, 2 * np.pi, size=planks)[plank]
    grain = 1 + 0.12 * np.sin(freq * x + 3 * np.sin(7 * y) + phase)
    img[...] = base * (tone * grain)[..., None]
    seam = (y * planks * n / planks) % (n / planks) < 1
    img[seam] *= 0.45
    return _clip(img)


def tiles(rng: np.random.Generator, n: int = 128, count: int = 4) -> np.ndarray:
    """Square tiles with grout lines and slight per-tile variation."""
    c1, c2 = random_color(rng, 0.5, 0.95) * 255, random_color(rng, 0.3, 0.9) * 255
    y, x = np.mgrid[0:n, 0:n]
    ty, tx = y * count // n, x * count // n
    checker = ((ty + tx) % 2).astype(float)[..., None]
    img = c1 * checker + c2 * (1 - checker)
    img = img * rng.uniform(0.92, 1.08, size=(count, count))[ty, tx][..., None]
    grout = ((y % (n // count)) < 2) | ((x % (n // count)) < 2)
    img[grout] = 200
    return _clip(img)


def carpet(rng: np.random.Generator, n: int = 64) -> np.ndarray:
    """Noisy carpet or fabric: a colour with per-pixel fibre noise."""
    color = random_color(rng, 0.2, 0.8) * 255
    noise = rng.normal(1.0, 0.12, size=(n, n, 1))
    return _clip(color * noise)


def rug(rng: np.random.Generator, n: int = 128) -> np.ndarray:
    """A patterned rug: border, field and a repeated diamond motif."""
    c_field, c_border, c_motif = (random_color(rng) * 255 for _ in range(3))
    y, x = np.mgrid[0:n, 0:n] / n
    img = np.empty((n, n, 3))
    img[...] = c_field
    k = rng.integers(3, 7)
    diamond = (np.abs((x * k) % 1 - 0.5) + np.abs((y * k) % 1 - 0.5)) < 0.25
    img[diamond] = c_motif
    border = (x < 0.08) | (x > 0.92) | (y < 0.08) | (y > 0.92)
    img[border] = c_border
    img *= rng.normal(1.0, 0.05, size=(n, n, 1))
    return _clip(img)


def wallpaper(rng: np.random.Generator, n: int = 128) -> np.ndarray:
    """Wall finish: plain paint with noise, vertical stripes, or a dotted pattern."""
    base = random_color(rng, 0.45, 0.95) * 255
    kind = rng.integers(0, 3)
    y, x = np.mgrid[0:n, 0:n] / n
    img = np.empty((n, n, 3))
    img[...] = base
    if kind == 1:
        stripes = rng.integers(4, 12)
        band = (x * stripes) % 1 < rng.uniform(0.3, 0.6)
        img[band] *= rng.uniform(0.75, 0.92)
    elif kind == 2:
        dots = rng.integers(5, 10)
        r = np.hypot((x * dots) % 1 - 0.5, (y * dots) % 1 - 0.5)
        img[r < 0.15] = random_color(rng) * 255
    img *= rng.normal(1.0, 0.03, size=(n, n, 1))
    return _clip(img)


def painting(rng: np.random.Generator, n: int = 64) -> np.ndarray:
    """An abstract painting: a gradient sky and a few coloured blobs."""
    y, x = np.mgrid[0:n, 0:n] / n
    top, bottom = random_color(rng) * 255, random_color(rng) * 255
    img = top * (1 - y[..., None]) + bottom * y[..., None]
    for _ in range(int(rng.integers(2, 6))):
        cx, cy, r = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.05, 0.25)
        img[np.hypot(x - cx, y - cy) < r] = random_color(rng) * 255
    return _clip(img)


def book_spines(rng: np.random.Generator, n: int = 64) -> np.ndarray:
    """A row of book spines for shelves: vertical bands of random colours and heights."""
    img = np.full((n, n, 3), 40.0)
    x = 0
    while x < n:
        w = int(rng.integers(2, 6))
        h = int(rng.integers(n // 2, n))
        img[n - h :, x : x + w] = random_color(rng) * 255
        x += w + int(rng.integers(0, 2))
    return _clip(img)
