"""Image differences: RMSE, relative MSE, CIEDE2000 and a false-colour map.

Images are (H, W, C) arrays of linear-light sRGB (C = 1, 3 or 4: gray is
repeated, alpha dropped). ``b`` is the reference wherever the measure is
not symmetric. Colour differences follow the CIE: linear sRGB → CIE XYZ
(the sRGB primaries, D65 white, no chromatic adaptation) → CIELAB under
D65 → ΔE2000, all by colour-science. The linear values are taken as
relative to the white Y = 1 (L* = 100), without tone mapping, so that a
ΔE2000 of about 1 is a just noticeable difference where the image is
displayed without exposure change; values above 1 (light sources) give
L* > 100.

Pixels that are not finite (NaN, ±Inf) in either image are left out of
every measure and counted in :attr:`ImageDifference.nonfinite`.

Files rendered by ``pbrmodels render`` or ``report`` carry their per-pixel
standard error (EXR layer ``stderr``); :func:`compare_files` then also says
whether the difference is within that noise
(:func:`pbrmodels.rendering.convergence.noise_test`).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import colour
import numpy as np

from pbrmodels.base.errors import UserError

#: CIE 1931 2° chromaticity of D65, the white of sRGB and of the CIELAB conversion.
D65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]

#: ε of the relative MSE, (a − b)² / (b² + ε) (Rousselle et al. 2011).
RELMSE_EPSILON = 1e-2


@dataclass(frozen=True)
class ImageDifference:
    """Difference measures of two images (``b`` the reference)."""

    rmse: float
    relmse: float
    delta_e_mean: float
    delta_e_p95: float
    width: int
    height: int
    nonfinite: int
    #: :class:`pbrmodels.rendering.convergence.NoiseTest` as a dict when either image carries its
    #: per-pixel standard error (an EXR ``stderr`` layer), else ``None``.
    noise: dict | None = None

    def as_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        """One line with every figure."""
        text = (f"RMSE {self.rmse:.5g}  relMSE {self.relmse:.5g}  "
                f"ΔE2000 mean {self.delta_e_mean:.3f}  p95 {self.delta_e_p95:.3f}  "
                f"({self.width}×{self.height})")
        text += f"  [{self.nonfinite} non-finite pixels ignored]" if self.nonfinite else ""
        if self.noise is not None:
            from pbrmodels.rendering.convergence import NoiseTest

            text += "\n" + NoiseTest(**self.noise).summary()
        return text


# ---------------------------------------------------------------- colour

def linear_srgb_to_Lab(rgb: np.ndarray) -> np.ndarray:
    """Linear-light sRGB (..., 3) to CIELAB (..., 3) under D65.

    Examples
    --------
    >>> [round(float(v), 1) + 0.0 for v in linear_srgb_to_Lab(np.array([1.0, 1.0, 1.0]))]
    [100.0, 0.0, 0.0]
    >>> round(float(linear_srgb_to_Lab(np.array([0.18, 0.18, 0.18]))[0]), 3)
    49.496
    """
    XYZ = colour.RGB_to_XYZ(np.asarray(rgb, dtype=np.float64), colour.RGB_COLOURSPACES["sRGB"],
                            chromatic_adaptation_transform=None, apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(XYZ, D65)


def delta_E_2000(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel CIEDE2000 between two linear sRGB images (..., 3).

    Examples
    --------
    >>> float(delta_E_2000(np.array([0.18, 0.18, 0.18]), np.array([0.18, 0.18, 0.18])))
    0.0
    >>> round(float(delta_E_2000(np.array([0.2, 0.1, 0.05]), np.array([0.2, 0.1, 0.06]))), 4)
    2.5322
    """
    return colour.delta_E(linear_srgb_to_Lab(a), linear_srgb_to_Lab(b), method="CIE 2000")


# ---------------------------------------------------------------- measures

def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root mean squared difference over pixels and channels (finite pixels only).

    Examples
    --------
    >>> rmse(np.zeros((2, 2, 3)), np.full((2, 2, 3), 0.5))
    0.5
    """
    a, b, ok = _finite_pair(a, b)
    return float(np.sqrt(np.mean(np.square(a[ok] - b[ok])))) if ok.any() else math.nan


def relative_mse(a: np.ndarray, b: np.ndarray, epsilon: float = RELMSE_EPSILON) -> float:
    """Mean of (a − b)² / (b² + ε) over pixels and channels, ``b`` the reference.

    Examples
    --------
    >>> round(relative_mse(np.full((1, 1, 3), 1.1), np.ones((1, 1, 3))), 6)
    0.009901
    """
    a, b, ok = _finite_pair(a, b)
    if not ok.any():
        return math.nan
    return float(np.mean(np.square(a[ok] - b[ok]) / (np.square(b[ok]) + epsilon)))


def compare_images(a: np.ndarray, b: np.ndarray, names: tuple[str, str] = ("A", "B")
                   ) -> tuple[ImageDifference, np.ndarray]:
    """All measures of ``a`` against the reference ``b``, and the (H, W)
    ΔE2000 map (NaN where a pixel is not finite).

    Raises :class:`UserError` when the images differ in size; ``names``
    name them in that message.
    """
    a, b = as_rgb(a), as_rgb(b)
    check_same_size(a, b, names)
    a64, b64, ok = _finite_pair(a, b)
    de = np.full(a.shape[:2], np.nan)
    if ok.any():
        de[ok] = delta_E_2000(a64[ok], b64[ok])
    values = de[ok]
    diff = ImageDifference(
        rmse=rmse(a, b),
        relmse=relative_mse(a, b),
        delta_e_mean=float(values.mean()) if values.size else math.nan,
        delta_e_p95=float(np.percentile(values, 95)) if values.size else math.nan,
        width=int(a.shape[1]),
        height=int(a.shape[0]),
        nonfinite=int((~ok).sum()),
    )
    return diff, de


def check_same_size(a: np.ndarray, b: np.ndarray, names: tuple[str, str] = ("A", "B")) -> None:
    """Raise :class:`UserError` unless ``a`` and ``b`` have the same width and height."""
    if a.shape[:2] != b.shape[:2]:
        raise UserError(f"cannot compare images of different size: {names[0]} is "
                        f"{a.shape[1]}×{a.shape[0]}, {names[1]} is {b.shape[1]}×{b.shape[0]} pixels")


def as_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) float64 from (H, W), (H, W, 1), (H, W, 3) or (H, W, 4)."""
    image = np.asarray(image, dtype=np.float64)
    if image.ndim == 2:
        image = image[..., None]
    if image.ndim != 3 or image.shape[2] not in (1, 3, 4):
        raise UserError(f"expected an (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) image, got shape {image.shape}")
    if image.shape[2] == 1:
        image = np.repeat(image, 3, axis=2)
    return image[..., :3]


def _finite_pair(a, b):
    a, b = as_rgb(a), as_rgb(b)
    ok = np.isfinite(a).all(axis=2) & np.isfinite(b).all(axis=2)
    return a, b, ok


# ---------------------------------------------------------------- false colour

#: matplotlib's viridis at 0, 0.1, ..., 1 (interpolated linearly in between).
_VIRIDIS = np.array([
    [0.267004, 0.004874, 0.329415], [0.282623, 0.140926, 0.457517], [0.253935, 0.265254, 0.529983],
    [0.206756, 0.371758, 0.553117], [0.163625, 0.471133, 0.558148], [0.127568, 0.566949, 0.550556],
    [0.134692, 0.658636, 0.517649], [0.266941, 0.748751, 0.440573], [0.477504, 0.821444, 0.318195],
    [0.741388, 0.873449, 0.149561], [0.993248, 0.906157, 0.143936],
])


def viridis(t: np.ndarray) -> np.ndarray:
    """Display-encoded RGB in [0, 1] (..., 3) of the viridis colour map at ``t`` ∈ [0, 1] (clipped)."""
    t = np.clip(np.nan_to_num(np.asarray(t, dtype=np.float64), nan=0.0), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(t.astype(int), len(_VIRIDIS) - 2)
    f = (t - i)[..., None]
    return _VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f


def nice_ceiling(value: float) -> float:
    """The smallest of 1, 2, 5 × 10^k that is ≥ ``value`` (at least 1).

    >>> nice_ceiling(0.3), nice_ceiling(3.2), nice_ceiling(17.0)
    (1.0, 5.0, 20.0)
    """
    if not math.isfinite(value) or value <= 1.0:
        return 1.0
    k = math.floor(math.log10(value))
    for m in (1, 2, 5, 10):
        if m * 10 ** k >= value * (1 - 1e-12):
            return float(m * 10 ** k)
    return float(10 ** (k + 1))  # pragma: no cover


def false_colour(delta_e: np.ndarray, vmax: float | None = None, *, legend: bool = True,
                 unit: str = "ΔE2000") -> np.ndarray:
    """An 8-bit (H', W, 3) viridis picture of ``delta_e`` (H, W) from 0 to
    ``vmax`` (default: the 99th percentile, rounded up to 1, 2 or 5 × 10^k),
    non-finite pixels magenta, with a labelled colour bar below when ``legend``."""
    from PIL import Image, ImageDraw

    from pbrmodels.images.imaging import label_font

    delta_e = np.asarray(delta_e, dtype=np.float64)
    finite = np.isfinite(delta_e)
    if vmax is None:
        vmax = nice_ceiling(float(np.percentile(delta_e[finite], 99))) if finite.any() else 1.0
    if not (vmax > 0 and math.isfinite(vmax)):
        raise UserError(f"the false-colour scale maximum must be a positive number, got {vmax}")
    rgb = viridis(delta_e / vmax)
    rgb[~finite] = (1.0, 0.0, 1.0)
    picture = np.round(rgb * 255).astype(np.uint8)
    if not legend:
        return picture
    h, w = picture.shape[:2]
    bar_h, text_h = max(6, h // 40), 14
    sheet = Image.new("RGB", (w, h + bar_h + text_h + 6), (24, 24, 24))
    sheet.paste(Image.fromarray(picture), (0, 0))
    margin = min(20, w // 10)
    ramp = viridis(np.linspace(0, 1, max(1, w - 2 * margin)))[None].repeat(bar_h, axis=0)
    sheet.paste(Image.fromarray(np.round(ramp * 255).astype(np.uint8)), (margin, h + 3))
    draw = ImageDraw.Draw(sheet)
    font = label_font()
    y = h + bar_h + 4
    draw.text((margin, y), "0", fill=(230, 230, 230), font=font)
    right = f"{vmax:g} {unit}"
    tw = draw.textlength(right, font=font)
    draw.text((w - margin - tw, y), right, fill=(230, 230, 230), font=font)
    mid = f"{vmax / 2:g}"
    draw.text(((w - draw.textlength(mid, font=font)) / 2, y), mid, fill=(230, 230, 230), font=font)
    return np.asarray(sheet)


# ---------------------------------------------------------------- files

def read_linear(path: str | os.PathLike) -> np.ndarray:
    """An image file as linear-light RGB: EXR as stored, PNG/JPEG sRGB-decoded."""
    from pbrmodels.images.imaging import read_image, srgb_to_linear

    image, linear = read_image(path)
    image = as_rgb(image)
    return image if linear else srgb_to_linear(image)


def read_stderr(path: str | os.PathLike) -> np.ndarray | None:
    """The per-pixel standard error an EXR written by ``pbrmodels render`` or
    ``report`` carries (layer :data:`~pbrmodels.rendering.convergence.STDERR_LAYER`), or ``None``."""
    from pbrmodels.rendering.convergence import STDERR_LAYER
    from pbrmodels.images.exr import read_exr

    if Path(path).suffix.lower() != ".exr":
        return None
    layer = read_exr(path)[1].get(STDERR_LAYER)
    return None if layer is None else as_rgb(layer)


def compare_files(path_a: str | os.PathLike, path_b: str | os.PathLike, out: str | os.PathLike | None = None,
                  *, vmax: float | None = None) -> ImageDifference:
    """Compare two image files (``b`` the reference); write the ΔE2000
    false-colour map to ``out`` (PNG) when given. The output path is checked
    before anything is computed and written atomically."""
    from pbrmodels.base.atomic import ensure_writable
    from pbrmodels.images.imaging import write_png

    if out is not None:
        out = ensure_writable(out)
        if Path(out).suffix.lower() != ".png":
            raise UserError(f"the difference image is written as PNG: {str(out)!r} should end in .png")
    a, b = read_linear(path_a), read_linear(path_b)
    diff, de = compare_images(a, b, (str(path_a), str(path_b)))
    from pbrmodels.rendering.convergence import noise_test

    noise = noise_test(a, b, read_stderr(path_a), read_stderr(path_b))
    if noise is not None:
        diff = replace(diff, noise=asdict(noise))
    if out is not None:
        write_png(out, false_colour(de, vmax), linear=False)
    return diff
