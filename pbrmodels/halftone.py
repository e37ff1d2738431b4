"""Halftoning and dithering: trading spatial resolution for intensity levels.

An image going to a device with few intensity levels (a printer, a 1-bit
display) is quantized to ``levels`` equally spaced values, and the
quantization error is hidden in patterns finer than the eye resolves:

=======================  ====================================================
method                   what decides each pixel
=======================  ====================================================
``threshold``            a fixed threshold (rounding to the nearest level)
``random``               a uniform random threshold per pixel (seedable)
``bayer``                a tiled Bayer (1973) ordered-dither matrix, 2^k size
``blue-noise``           a tiled void-and-cluster matrix (Ulichney 1993)
``floyd-steinberg``      error diffusion, 7 3 5 1 / 16 (Floyd & Steinberg 1976)
``three-eighths``        error diffusion, the seeds' 3/8 right, 3/8 below,
                         2/8 below-right (a simplified Floyd-Steinberg)
``jarvis-judice-ninke``  error diffusion to 12 neighbours / 48 (1976)
``stucki``               error diffusion to 12 neighbours / 42 (1981)
``atkinson``             error diffusion of 6/8 of the error (Bill Atkinson,
                         Apple); highlights and shadows clip
=======================  ====================================================

Error diffusion runs in raster order or, with ``serpentine=True``, in
boustrophedon order (odd rows right to left with the kernel mirrored,
Ulichney 1987), which breaks up the directional "worms" of raster order.

Tone
----
Every method works on a *tone* image: values in [0, 1], clipped, in one of
two spaces, chosen by ``space``:

- ``"display"`` (default): sRGB-encoded values, as a PNG stores them and as
  the classic algorithms and Pillow's ``Image.convert("1")`` dither them.
  The output levels k / (levels - 1) are equally spaced device codes.
- ``"linear"``: linear light. Levels are equally spaced in light, and the
  area average of a halftone then reproduces the light of the original
  (what the eye integrates); write them out with the sRGB encoding.

:func:`to_tone` converts a linear-light image (a render, an EXR) or a
display-encoded one (a PNG) into the tone image, with colour-science's sRGB
transfer functions (IEC 61966-2-1), either to grey by luminance or per
channel. Luminance is Y = 0.2126 R + 0.7152 G + 0.0722 B of linear sRGB /
Rec. 709 RGB (ITU-R BT.709-6, the Y row of colour-science's sRGB
RGB-to-XYZ matrix), computed in linear light, then encoded if
``space="display"``.

Quality
-------
:func:`eye_mse` is the mean squared error between the original tone and the
halftone after both are blurred by a Gaussian modelling the eye's low-pass
(see :func:`eye_sigma` for its width in pixels from the viewing distance);
:func:`radial_power_spectrum` is Ulichney's radially averaged power spectrum,
whose low-frequency part is small for blue-noise patterns.

Speed
-----
Error diffusion is sequential: each pixel needs the error of the one before,
so it neither vectorizes in NumPy nor suits Dr.Jit's or JAX's data-parallel
JITs, and a Python loop is hundreds of times too slow. The scan is
compiled with Numba, the NumPy-aware LLVM JIT that is maintained by the
PyData community with regular releases and binary wheels for every platform
we support (no C compiler needed at install time, unlike Cython or a C
extension). It runs at about the speed of Pillow's C Floyd-Steinberg while
keeping every kernel, any number of levels and serpentine order in one
readable function. The compiled code is cached on disk (``cache=True``), so
only the first use on a machine pays the compile time (a few seconds).

References
----------
- B. E. Bayer, "An optimum method for two-level rendition of continuous-tone
  pictures", IEEE Int. Conf. on Communications, 1973, 26-11–26-15.
- R. W. Floyd and L. Steinberg, "An adaptive algorithm for spatial
  greyscale", Proc. SID 17(2), 1976, 75–77.
- J. F. Jarvis, C. N. Judice and W. H. Ninke, "A survey of techniques for
  the display of continuous tone pictures on bilevel displays", Computer
  Graphics and Image Processing 5(1), 1976, 13–40.
- P. Stucki, "MECCA – a multiple-error correcting computation algorithm for
  bilevel image hardcopy reproduction", IBM Research Report RZ1060, 1981.
- R. Ulichney, "Digital Halftoning", MIT Press, 1987.
- R. Ulichney, "The void-and-cluster method for dither array generation",
  Proc. SPIE 1913, 1993, 332–343.
- R. Näsänen, "Visibility of halftone dot textures", IEEE Trans. Systems,
  Man and Cybernetics 14(6), 1984, 920–924.
- J. Sullivan, L. Ray and R. Miller, "Design of minimum visual modulation
  halftone patterns", IEEE Trans. Systems, Man and Cybernetics 21(1), 1991,
  33–38.
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass

import numpy as np

__all__ = [
    "METHODS",
    "ERROR_KERNELS",
    "ErrorKernel",
    "to_tone",
    "halftone",
    "threshold",
    "random_dither",
    "bayer_matrix",
    "void_and_cluster",
    "ordered_dither",
    "error_diffusion",
    "pixels_per_degree",
    "eye_sigma",
    "eye_filter",
    "eye_mse",
    "radial_power_spectrum",
    "compare_methods",
    "DEFAULT_PIXELS_PER_DEGREE",
    "DEFAULT_MATRIX_SIZE",
]

#: Rec. 709 / sRGB luminance weights of linear RGB (BT.709-6 item 3.2).
LUMINANCE_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])


# ----------------------------------------------------------------------------
# Error-diffusion kernels
# ----------------------------------------------------------------------------

@dataclass(frozen=True)
class ErrorKernel:
    """An error-diffusion kernel: where the quantization error of a pixel goes.

    ``weights`` is a 3 × 5 table of numerators: rows are the current row and
    the two below (dy = 0, 1, 2), columns are dx = -2 … 2 in raster order;
    the current pixel is row 0, column 2 and must, like everything before it
    in row 0, be 0. Each weight is divided by ``divisor``.

    Examples
    --------
    >>> k = ERROR_KERNELS["floyd-steinberg"]
    >>> (k.matrix[:2, 1:4] * 16).astype(int)
    array([[0, 0, 7],
           [3, 5, 1]])
    >>> float(ERROR_KERNELS["atkinson"].total)
    0.75
    """

    name: str
    weights: tuple[tuple[int, int, int, int, int], ...]
    divisor: int
    reference: str = ""

    def __post_init__(self):
        table = np.asarray(self.weights, dtype=float)
        if table.shape != (3, 5) or np.any(table < 0) or np.any(table[0, :3] != 0):
            raise ValueError(f"error kernel {self.name!r}: weights must be a 3x5 table of non-negative "
                             "numerators with nothing at or before the current pixel (row 0, columns 0-2)")
        if not self.divisor > 0:
            raise ValueError(f"error kernel {self.name!r}: divisor must be positive")

    @property
    def matrix(self) -> np.ndarray:
        """The (3, 5) weights divided by the divisor, as floats."""
        return np.asarray(self.weights, dtype=float) / self.divisor

    @property
    def total(self) -> float:
        """The fraction of the error passed on (1 except for Atkinson's 3/4)."""
        return float(np.sum(self.weights)) / self.divisor


ERROR_KERNELS: dict[str, ErrorKernel] = {
    k.name: k for k in (
        ErrorKernel("floyd-steinberg", ((0, 0, 0, 7, 0), (0, 3, 5, 1, 0), (0, 0, 0, 0, 0)), 16,
                    "Floyd & Steinberg 1976"),
        ErrorKernel("three-eighths", ((0, 0, 0, 3, 0), (0, 0, 3, 2, 0), (0, 0, 0, 0, 0)), 8,
                    "the seeds' simplified Floyd-Steinberg: 3/8 right, 3/8 below, 2/8 below-right"),
        ErrorKernel("jarvis-judice-ninke", ((0, 0, 0, 7, 5), (3, 5, 7, 5, 3), (1, 3, 5, 3, 1)), 48,
                    "Jarvis, Judice & Ninke 1976"),
        ErrorKernel("stucki", ((0, 0, 0, 8, 4), (2, 4, 8, 4, 2), (1, 2, 4, 2, 1)), 42, "Stucki 1981"),
        ErrorKernel("atkinson", ((0, 0, 0, 1, 1), (0, 1, 1, 1, 0), (0, 0, 1, 0, 0)), 8,
                    "Bill Atkinson (Apple, 1980s: MacPaint, HyperCard); diffuses only 6/8 of the error"),
    )
}

#: Every method :func:`halftone` accepts, in the order a contact sheet shows them.
METHODS = ("threshold", "random", "bayer", "blue-noise", *ERROR_KERNELS)

#: Side of the dither matrix when :func:`halftone` is given no ``size``.
DEFAULT_MATRIX_SIZE = {"bayer": 8, "blue-noise": 64}


# ----------------------------------------------------------------------------
# Input checks and conversion to a tone image
# ----------------------------------------------------------------------------

def _check_levels(levels) -> int:
    if isinstance(levels, bool) or not isinstance(levels, numbers.Integral) or levels < 2:
        raise ValueError(f"levels must be an integer >= 2, got {levels!r}")
    if levels > 65536:
        raise ValueError(f"levels must be at most 65536, got {levels}")
    return int(levels)


def _check_image(image, what: str = "tone") -> np.ndarray:
    """A float (H, W) or (H, W, C) array without NaN, as float32 or float64."""
    array = np.asarray(image) if isinstance(image, np.ndarray) else np.asarray(image, dtype=float)
    if array.dtype == object or not (np.issubdtype(array.dtype, np.floating) or array.dtype == bool):
        raise ValueError(f"{what} image must hold floats in [0, 1], got dtype {array.dtype}"
                         + (" (divide 8-bit data by 255)" if np.issubdtype(array.dtype, np.integer) else ""))
    if array.ndim not in (2, 3) or array.size == 0:
        raise ValueError(f"{what} image must be a non-empty (H, W) or (H, W, C) array, got shape {array.shape}")
    if array.dtype == bool or array.dtype.itemsize < 4:
        array = array.astype(np.float32)
    if np.isnan(np.min(array)):
        raise ValueError(f"{what} image contains NaN")
    return array


def to_tone(image, *, linear: bool, color: str = "luminance", space: str = "display") -> np.ndarray:
    """Convert an image into the tone image that the halftoning methods take.

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, C) floats
        Linear light (``linear=True``: a render or an EXR; values above 1
        clip to 1) or display-encoded sRGB in [0, 1] (``linear=False``: a
        PNG read as floats). C is 1, 3 (RGB) or 4 (RGBA; alpha is dropped).
    linear : bool
        Whether ``image`` is in linear light. Required: there is no safe guess.
    color : {"luminance", "channels"}
        ``"luminance"``: one grey channel, Y = 0.2126 R + 0.7152 G + 0.0722 B
        of the linear RGB. ``"channels"``: every colour channel separately.
    space : {"display", "linear"}
        The space the tone (and so the levels and the diffused error) lives in.

    Returns
    -------
    numpy.ndarray
        (H, W) for ``"luminance"`` or a 2-D input, else (H, W, C) with C ≤ 3;
        float32 in [0, 1].

    Examples
    --------
    >>> import numpy as np
    >>> to_tone(np.full((1, 2, 3), 0.5), linear=False).tolist()   # display grey stays
    [[0.5, 0.5]]
    >>> round(float(to_tone(np.full((1, 1, 3), 0.18), linear=True)[0, 0]), 4)   # 18 % grey
    0.4614
    >>> round(float(to_tone([[[1.0, 0.0, 0.0]]], linear=True, space="linear")[0, 0]), 4)   # red
    0.2126
    """
    import colour   # imported here: it takes half a second, and only this function needs it

    if color not in ("luminance", "channels"):
        raise ValueError(f"color must be 'luminance' or 'channels', got {color!r}")
    if space not in ("display", "linear"):
        raise ValueError(f"space must be 'display' or 'linear', got {space!r}")
    data = _check_image(image, "input")
    if data.ndim == 3:
        if data.shape[2] not in (1, 3, 4):
            raise ValueError(f"input image must have 1, 3 or 4 channels, got {data.shape[2]}")
        data = data[..., 0] if data.shape[2] == 1 else data[..., :3]
    data = np.clip(data, 0.0, 1.0)
    grey = data.ndim == 2 or color == "channels"
    if grey and bool(linear) == (space == "linear"):
        return data.astype(np.float32)      # already in the tone space: no round trip
    if not linear:
        data = colour.cctf_decoding(data, function="sRGB")
    if not grey:
        data = data @ LUMINANCE_WEIGHTS
    if space == "display":
        data = colour.cctf_encoding(np.clip(data, 0.0, 1.0), function="sRGB")
    return np.clip(data, 0.0, 1.0).astype(np.float32)


# ----------------------------------------------------------------------------
# Point methods: threshold, random and ordered dither
# ----------------------------------------------------------------------------

def _dither(tone: np.ndarray, offset, levels: int) -> np.ndarray:
    """Level index floor(t·(levels-1) + offset), offset in [0, 1), as tone."""
    s = np.float32(levels - 1)
    k = np.floor(np.clip(tone, 0.0, 1.0).astype(np.float32) * s + offset)
    return (np.clip(k, 0.0, s) / s).astype(np.float32)


def threshold(tone, levels: int = 2, *, threshold: float = 0.5) -> np.ndarray:
    """Quantize with one fixed threshold between neighbouring levels.

    A value goes to the upper of the two levels around it when it lies at
    least ``threshold`` of the way from the lower one; 0.5 is rounding to
    the nearest level.

    Parameters
    ----------
    tone : array_like, (H, W) or (H, W, C)
        Tone image in [0, 1] (see :func:`to_tone`); values outside clip.
    levels : int
        Number of output levels, at least 2.
    threshold : float
        Position of the threshold between two levels, in (0, 1].

    Returns
    -------
    numpy.ndarray
        float32 of the shape of ``tone``, values k / (levels - 1).

    Examples
    --------
    >>> threshold([[0.2, 0.5, 0.8]]).tolist()
    [[0.0, 1.0, 1.0]]
    >>> threshold([[0.2, 0.5, 0.8]], levels=3).tolist()
    [[0.0, 0.5, 1.0]]
    """
    tone = _check_image(tone)
    if not 0.0 < threshold <= 1.0:
        raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
    return _dither(tone, np.float32(1.0 - threshold), _check_levels(levels))


def random_dither(tone, levels: int = 2, *, seed: int | np.random.Generator = 0) -> np.ndarray:
    """Dither with a uniformly distributed random threshold at every pixel.

    Preserves the mean in expectation; the noise is white (flat spectrum),
    so it is grainy at low frequencies, where the eye sees it. Colour
    channels get independent noise.

    Parameters
    ----------
    tone : array_like, (H, W) or (H, W, C)
        Tone image in [0, 1].
    levels : int
        Number of output levels, at least 2.
    seed : int or numpy.random.Generator
        Seed of NumPy's default generator (PCG64): the same seed gives the
        same halftone.

    Examples
    --------
    >>> random_dither(np.full((2, 6), 0.5), seed=1).astype(int)
    array([[0, 1, 1, 1, 0, 0],
           [1, 1, 0, 0, 1, 0]])
    """
    tone = _check_image(tone)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return _dither(tone, rng.random(tone.shape, dtype=np.float32), _check_levels(levels))


def bayer_matrix(size: int = 8) -> np.ndarray:
    """Bayer's ordered-dither index matrix of side ``size`` (a power of two).

    Built by the recursion M(2n) = [[4M, 4M+2], [4M+3, 4M+1]] from
    M(1) = [[0]]; every index 0 … size²-1 appears once. Pixel (y, x) turns on
    when its tone is at least (M[y % n, x % n] + 0.5) / n², so a flat field
    of tone j / n² turns on exactly the j pixels of lowest index in every tile.

    Examples
    --------
    >>> bayer_matrix(2)
    array([[0, 2],
           [3, 1]])
    >>> bayer_matrix(4)
    array([[ 0,  8,  2, 10],
           [12,  4, 14,  6],
           [ 3, 11,  1,  9],
           [15,  7, 13,  5]])
    """
    if isinstance(size, bool) or not isinstance(size, numbers.Integral) or size < 2 or size & (size - 1):
        raise ValueError(f"Bayer matrix size must be a power of two >= 2, got {size!r}")
    m = np.zeros((1, 1), dtype=np.int64)
    while m.shape[0] < size:
        m = np.block([[4 * m, 4 * m + 2], [4 * m + 3, 4 * m + 1]])
    return m


@functools.lru_cache(maxsize=16)
def _void_and_cluster(size: int, sigma: float, seed: int) -> np.ndarray:
    n = size * size
    # Toroidal Gaussian energy filter, tiled twice so that the filter centred
    # at (y, x) is the view kernel2[size - y:, size - x:] (no copy, no roll).
    d = np.minimum(np.arange(size), size - np.arange(size)).astype(np.float64)
    g = np.exp(-d ** 2 / (2.0 * sigma ** 2))
    kernel2 = np.tile(np.outer(g, g), (2, 2))

    def splat(energy, i, sign):
        y, x = divmod(int(i), size)
        energy += sign * kernel2[size - y:2 * size - y, size - x:2 * size - x]

    # --- initial binary pattern: a tenth of the pixels, at random
    rng = np.random.default_rng(seed)
    ones = np.zeros((size, size), dtype=bool)
    energy = np.zeros((size, size))
    for i in np.sort(rng.choice(n, size=max(1, n // 10), replace=False)):
        ones.flat[i] = True
        splat(energy, i, 1.0)      # plain sums, not an FFT: the same bits everywhere

    def tightest_cluster(energy, ones):
        return int(np.argmax(np.where(ones, energy, -np.inf)))

    def largest_void(energy, ones):
        return int(np.argmin(np.where(ones, np.inf, energy)))

    # --- prototype: move the tightest cluster into the largest void until stable
    while True:
        c = tightest_cluster(energy, ones)
        ones.flat[c] = False
        splat(energy, c, -1.0)
        v = largest_void(energy, ones)
        if v == c:
            ones.flat[c] = True
            splat(energy, c, 1.0)
            break
        ones.flat[v] = True
        splat(energy, v, 1.0)
    prototype, prototype_energy, count = ones.copy(), energy.copy(), int(ones.sum())

    rank = np.empty(n, dtype=np.int64)
    # --- phase 1: rank the prototype's ones, removing tightest clusters
    for r in range(count - 1, -1, -1):
        c = tightest_cluster(energy, ones)
        ones.flat[c] = False
        splat(energy, c, -1.0)
        rank[c] = r
    # --- phases 2 and 3: fill the largest voids up to all ones. Ulichney's
    # phase 3 (beyond half) picks the tightest cluster of zeros, i.e. the
    # maximum of the zeros' energy, which is sum(kernel) minus the ones'
    # energy: the same pixel as the largest void, so one loop does both.
    ones, energy = prototype, prototype_energy
    free = np.where(ones, np.inf, energy)
    for r in range(count, n):
        v = int(np.argmin(free))
        ones.flat[v] = True
        splat(free, v, 1.0)
        free.flat[v] = np.inf
        rank[v] = r
    rank = rank.reshape(size, size)
    rank.setflags(write=False)
    return rank


def void_and_cluster(size: int = 64, *, sigma: float = 1.5, seed: int = 0) -> np.ndarray:
    """A blue-noise dither index matrix by Ulichney's void-and-cluster method.

    The matrix tiles seamlessly (the energy filter wraps around). Steps, as in
    Ulichney (1993): a random initial pattern of ones (a tenth of the
    pixels) is relaxed by repeatedly moving its tightest cluster (largest
    Gaussian energy among the ones) into its largest void (smallest energy
    among the zeros) until the two coincide; its ones are ranked by removing
    tightest clusters; then the largest voids are filled in turn until every
    pixel is ranked. Ties go to the lowest raster index, so the result is a
    deterministic function of ``(size, sigma, seed)``; it is cached, and
    returned read-only.

    Parameters
    ----------
    size : int
        Side of the square matrix (≥ 4; need not be a power of two).
    sigma : float
        Standard deviation in pixels of the Gaussian energy filter (Ulichney's 1.5).
    seed : int
        Seed of the initial random pattern.

    Returns
    -------
    numpy.ndarray
        (size, size) int64, a permutation of 0 … size²-1; use like
        :func:`bayer_matrix`.

    Examples
    --------
    >>> m = void_and_cluster(16)
    >>> sorted(m.ravel().tolist()) == list(range(256))
    True
    >>> m[:2, :6]
    array([[100, 150, 233,  82, 218,  64],
           [225,   2, 114, 140, 189, 165]])
    """
    if isinstance(size, bool) or not isinstance(size, numbers.Integral) or size < 4:
        raise ValueError(f"void-and-cluster size must be an integer >= 4, got {size!r}")
    if not (sigma > 0 and math.isfinite(sigma)):
        raise ValueError(f"sigma must be positive, got {sigma!r}")
    return _void_and_cluster(int(size), float(sigma), int(seed))


def ordered_dither(tone, matrix, levels: int = 2) -> np.ndarray:
    """Ordered dither with a tiled index matrix (Bayer, void-and-cluster, …).

    A matrix of n index values 0 … n-1 gives the thresholds (index + 0.5) / n
    between two neighbouring levels; the matrix is tiled from the top-left
    pixel, and the same thresholds serve every colour channel.

    Parameters
    ----------
    tone : array_like, (H, W) or (H, W, C)
        Tone image in [0, 1].
    matrix : array_like, (h, w) integers
        A permutation of 0 … h·w-1, e.g. :func:`bayer_matrix` or
        :func:`void_and_cluster`.
    levels : int
        Number of output levels, at least 2.

    Examples
    --------
    >>> ordered_dither(np.full((4, 4), 0.25), bayer_matrix(4)).astype(int)
    array([[1, 0, 1, 0],
           [0, 0, 0, 0],
           [1, 0, 1, 0],
           [0, 0, 0, 0]])
    """
    tone = _check_image(tone)
    matrix = np.asarray(matrix)
    if matrix.ndim != 2 or not np.issubdtype(matrix.dtype, np.integer) or \
            not np.array_equal(np.sort(matrix, axis=None), np.arange(matrix.size)):
        raise ValueError("dither matrix must be a 2-D permutation of the integers 0 ... n-1")
    h, w = tone.shape[:2]
    thresholds = (matrix.astype(np.float32) + np.float32(0.5)) / np.float32(matrix.size)
    tiled = np.tile(thresholds, (-(-h // matrix.shape[0]), -(-w // matrix.shape[1])))[:h, :w]
    offset = np.float32(1.0) - (tiled if tone.ndim == 2 else tiled[..., None])
    return _dither(tone, offset, _check_levels(levels))


# ----------------------------------------------------------------------------
# Error diffusion (compiled)
# ----------------------------------------------------------------------------

def _make_diffuser(binary: bool, cache: bool = True):
    """Compile the error-diffusion scan, specialised for two levels or more.

    ``binary`` is a closure constant, so Numba prunes the other branch; the
    cache keeps one entry per value. Notes on speed: the error of the
    current row travels in registers (e1, e2), the error for the next two
    rows is summed in registers (a0…a3, b0…b3) and stored once per pixel,
    and the two-level quantizer is a select, so the serial dependency per
    pixel is one multiply-add and a compare. Indices are unsigned so that
    Numba emits no negative-index wrap-around.
    """
    import numba
    from numba import uint64

    def diffuse(tone, weights, levels, serpentine, out):
        h, w = tone.shape
        src = tone.ravel()
        dst = out.ravel()
        s = np.float32(levels - 1)
        inv = np.float32(1.0) / s
        zero, half, one = np.float32(0.0), np.float32(0.5), np.float32(1.0)
        w01, w02 = weights[0, 3], weights[0, 4]
        w10, w11, w12, w13, w14 = weights[1, 0], weights[1, 1], weights[1, 2], weights[1, 3], weights[1, 4]
        w20, w21, w22, w23, w24 = weights[2, 0], weights[2, 1], weights[2, 2], weights[2, 3], weights[2, 4]
        deep = w20 != 0 or w21 != 0 or w22 != 0 or w23 != 0 or w24 != 0
        # three error rows (this one and the two below), padded by 2 each side
        stride = w + 4
        buf = np.zeros(3 * stride, np.float32)
        uw, u1, u2 = uint64(w), uint64(1), uint64(2)
        for y in range(h):
            cur = uint64((y % 3) * stride + 2)
            nxt = uint64(((y + 1) % 3) * stride + 2)
            nn = uint64(((y + 2) % 3) * stride + 2)
            row = uint64(y) * uw
            # --- scan direction: odd rows run backwards in serpentine order.
            # Offsets below are along the scan, so this mirrors the kernel.
            if serpentine and (y & 1) == 1:
                x, step, behind = uw - u1, uint64(-1), u2
            else:
                x, step, behind = uint64(0), u1, uint64(-2)
            e1 = e2 = zero                      # errors of the last two pixels
            a0 = a1 = a2 = a3 = zero            # next row, positions x-1 … x+2
            b0 = b1 = b2 = b3 = zero            # row after, same positions
            for _ in range(w):
                # --- the pixel plus the error sent to it
                u = min(max(src[row + x], zero), one) * s
                u = (u + buf[cur + x] + e2 * w02) + e1 * w01
                # --- quantize (in units of one level step)
                if binary:
                    e = u - one if u >= half else u
                    dst[row + x] = u - e        # exact: u - 1 is exact for u >= 1/2
                else:
                    k = min(max(np.floor(u + half), zero), s)
                    e = u - k
                    dst[row + x] = k * inv
                e2 = e1
                e1 = e
                # --- diffuse to the rows below; position x-2 (along the scan) is complete
                buf[nxt + x + behind] += a0 + e * w10
                a0 = a1 + e * w11
                a1 = a2 + e * w12
                a2 = a3 + e * w13
                a3 = e * w14
                if deep:
                    buf[nn + x + behind] += b0 + e * w20
                    b0 = b1 + e * w21
                    b1 = b2 + e * w22
                    b2 = b3 + e * w23
                    b3 = e * w24
                x += step
            # --- flush the last two positions of the row (the rest fall off it)
            buf[nxt + x + behind] += a0
            buf[nxt + x + behind + step] += a1
            if deep:
                buf[nn + x + behind] += b0
                buf[nn + x + behind + step] += b1
            for j in range(stride):
                buf[cur - u2 + uint64(j)] = zero
        return out

    return numba.njit(cache=cache, nogil=True, boundscheck=False, error_model="numpy")(diffuse)


@functools.lru_cache(maxsize=2)
def _diffuser(binary: bool):
    return _make_diffuser(binary)


#: What a kernel loaded from Numba's disk cache has raised when its cached environment was
#: unusable (seen twice in a test run's long-lived process, never reproduced in isolation).
_BROKEN_CACHE = "NRT_adapt_ndarray_to_python"


def _diffuse_channels(diffuse, tone, weights, levels: int, serpentine: bool):
    if tone.ndim == 2:
        return diffuse(np.ascontiguousarray(tone, dtype=np.float32), weights, levels, bool(serpentine),
                       np.empty(tone.shape, np.float32))
    out = np.empty(tone.shape, np.float32)
    for c in range(tone.shape[2]):
        out[..., c] = diffuse(np.ascontiguousarray(tone[..., c], dtype=np.float32), weights, levels,
                              bool(serpentine), np.empty(tone.shape[:2], np.float32))
    return out


def error_diffusion(tone, kernel: str | ErrorKernel = "floyd-steinberg", levels: int = 2, *,
                    serpentine: bool = False) -> np.ndarray:
    """Quantize pixel by pixel, passing each pixel's error on to its neighbours.

    Each pixel, plus the error sent to it, is rounded to the nearest of
    ``levels`` levels; its error (value minus level) is split among the
    not-yet-visited neighbours by the kernel's weights (see
    :data:`ERROR_KERNELS`). Error that would leave the image is dropped.
    The arithmetic is float32, the same on every machine (no fused
    multiply-adds).

    Parameters
    ----------
    tone : array_like, (H, W) or (H, W, C)
        Tone image in [0, 1]; values outside clip. Channels are diffused
        independently.
    kernel : str or ErrorKernel
        ``"floyd-steinberg"``, ``"three-eighths"``, ``"jarvis-judice-ninke"``,
        ``"stucki"``, ``"atkinson"`` or a custom :class:`ErrorKernel`.
    levels : int
        Number of output levels, at least 2.
    serpentine : bool
        Scan odd rows right to left with the kernel mirrored.

    Returns
    -------
    numpy.ndarray
        float32 of the shape of ``tone``, values k / (levels - 1).

    Examples
    --------
    >>> error_diffusion(np.full((4, 8), 0.5)).astype(int)   # the checkerboard of 50 % grey
    array([[1, 0, 1, 0, 1, 0, 1, 0],
           [0, 1, 0, 1, 0, 1, 0, 1],
           [1, 0, 1, 0, 1, 0, 1, 0],
           [0, 1, 0, 1, 0, 1, 0, 1]])
    >>> ramp = np.linspace(0, 1, 8)[None].repeat(2, 0)
    >>> error_diffusion(ramp, levels=3).tolist()   # three levels: 0, 1/2, 1
    [[0.0, 0.0, 0.5, 0.5, 0.5, 0.5, 1.0, 1.0], [0.0, 0.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0]]
    """
    if isinstance(kernel, str):
        if kernel not in ERROR_KERNELS:
            raise ValueError(f"unknown error-diffusion kernel {kernel!r}; known: {', '.join(ERROR_KERNELS)}")
        kernel = ERROR_KERNELS[kernel]
    elif not isinstance(kernel, ErrorKernel):
        raise TypeError(f"kernel must be a name or an ErrorKernel, got {type(kernel).__name__}")
    levels = _check_levels(levels)
    tone = _check_image(tone)
    weights = kernel.matrix.astype(np.float32)
    try:
        return _diffuse_channels(_diffuser(levels == 2), tone, weights, levels, serpentine)
    except RuntimeError as error:
        if _BROKEN_CACHE not in str(error):
            raise
        import logging

        logging.getLogger("pbrmodels").warning("halftone: Numba's cached error-diffusion kernel failed (%s); "
                                               "compiled it afresh, without the cache", error)
        _diffuser.cache_clear()
        return _diffuse_channels(_make_diffuser(levels == 2, cache=False), tone, weights, levels, serpentine)


# ----------------------------------------------------------------------------
# One entry point
# ----------------------------------------------------------------------------

def halftone(image, method: str = "floyd-steinberg", *, linear: bool, levels: int = 2,
             serpentine: bool = False, color: str = "luminance", space: str = "display",
             size: int | None = None, seed: int = 0) -> np.ndarray:
    """Halftone an image by any of :data:`METHODS`.

    Converts ``image`` with :func:`to_tone`, then applies the method.

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, C)
        Linear-light or display-encoded image (say which with ``linear``).
    method : str
        One of :data:`METHODS`.
    linear : bool
        Whether ``image`` is linear light (True) or display-encoded (False).
    levels : int
        Number of output levels, at least 2 (default 2, black and white).
    serpentine : bool
        Serpentine scan for the error-diffusion methods.
    color, space : str
        See :func:`to_tone`.
    size : int, optional
        Side of the dither matrix: ``bayer`` (power of two, default 8),
        ``blue-noise`` (default 64).
    seed : int
        Seed of ``random`` and of the ``blue-noise`` matrix.

    Returns
    -------
    numpy.ndarray
        float32, (H, W) (luminance) or (H, W, C) (channels), values
        k / (levels - 1) in the tone ``space``: write with
        ``pbrmodels.images.imaging.write_png(path, out, linear=(space == "linear"))``.

    Examples
    --------
    >>> ramp = np.linspace(0.0, 1.0, 8)[None, :].repeat(2, axis=0)
    >>> halftone(ramp, "bayer", linear=False, size=2).astype(int)
    array([[0, 0, 1, 0, 1, 1, 1, 1],
           [0, 0, 0, 1, 0, 1, 0, 1]])
    """
    if method not in METHODS:
        raise ValueError(f"unknown halftoning method {method!r}; known: {', '.join(METHODS)}")
    levels = _check_levels(levels)
    if size is not None and method not in DEFAULT_MATRIX_SIZE:
        raise ValueError(f"size applies to the bayer and blue-noise methods, not {method!r}")
    matrix = None
    if method == "bayer":
        matrix = bayer_matrix(DEFAULT_MATRIX_SIZE[method] if size is None else size)
    elif method == "blue-noise":
        matrix = void_and_cluster(DEFAULT_MATRIX_SIZE[method] if size is None else size, seed=seed)
    tone = to_tone(image, linear=linear, color=color, space=space)
    if method == "threshold":
        return threshold(tone, levels)
    if method == "random":
        return random_dither(tone, levels, seed=seed)
    if matrix is not None:
        return ordered_dither(tone, matrix, levels)
    return error_diffusion(tone, method, levels, serpentine=serpentine)


# ----------------------------------------------------------------------------
# Quality: the eye's low-pass, the radially averaged power spectrum
# ----------------------------------------------------------------------------

#: Näsänen's (1984) exponential fit of the eye's contrast sensitivity,
#: exp(-f / (c ln L + d)) with f in cycles per degree; c, d as fitted there.
_NASANEN_C, _NASANEN_D = 0.525, 3.91


def pixels_per_degree(viewing_distance: float, pixel_pitch: float) -> float:
    """Pixels per degree of visual angle at the centre of view.

    ``viewing_distance`` and ``pixel_pitch`` are in the same unit
    (e.g. millimetres): ppd = 2 d tan(0.5°) / pitch.

    Examples
    --------
    >>> round(pixels_per_degree(500.0, 25.4 / 96), 2)   # 96 dpi screen at 50 cm
    32.98
    >>> round(pixels_per_degree(254.0, 25.4 / 300), 1)  # 300 dpi print at 10 in
    52.4
    """
    if not (viewing_distance > 0 and pixel_pitch > 0):
        raise ValueError("viewing distance and pixel pitch must be positive")
    return 2.0 * viewing_distance * math.tan(math.radians(0.5)) / pixel_pitch


#: A 96 dpi screen seen from 50 cm, ≈ 33 pixels per degree.
DEFAULT_PIXELS_PER_DEGREE = pixels_per_degree(500.0, 25.4 / 96.0)


def eye_sigma(pixels_per_degree: float = DEFAULT_PIXELS_PER_DEGREE, *,
              luminance: float = 11.0) -> float:
    """Standard deviation, in pixels, of the Gaussian that models the eye.

    The eye's low-pass is Näsänen's (1984) exponential contrast-sensitivity
    fit H(f) = exp(-f / f0), f0 = 0.525 ln L + 3.91 cycles per degree at
    adaptation luminance L cd/m² (as used for halftone design by Sullivan,
    Ray & Miller 1991 and in direct binary search). The Gaussian
    exp(-2π²σ²f²) is matched to it at half amplitude, f½ = f0 ln 2:

        σ = sqrt(ln 2 / 2) / (π f½) degrees = that × pixels_per_degree pixels.

    At 11 cd/m², σ = 0.0523°: 1.72 px on a 96 dpi screen at 50 cm
    (33 px/deg, the default), 2.74 px for a 300 dpi print at 10 in.

    Examples
    --------
    >>> round(eye_sigma(), 3)
    1.725
    >>> round(eye_sigma(pixels_per_degree(254.0, 25.4 / 300)), 2)
    2.74
    """
    if not (pixels_per_degree > 0 and luminance > 0):
        raise ValueError("pixels per degree and luminance must be positive")
    f0 = _NASANEN_C * math.log(luminance) + _NASANEN_D
    f_half = f0 * math.log(2.0)
    return math.sqrt(math.log(2.0) / 2.0) / (math.pi * f_half) * pixels_per_degree


def eye_filter(image, sigma: float | None = None) -> np.ndarray:
    """Blur an (H, W) or (H, W, C) image with the eye's Gaussian (float64).

    ``sigma`` in pixels defaults to :func:`eye_sigma` (); the kernel is
    truncated at 4σ, and the image is mirrored at its borders.

    Examples
    --------
    >>> bool(np.allclose(eye_filter(np.full((3, 3), 0.25)), 0.25))   # flat stays flat
    True
    """
    sigma = eye_sigma() if sigma is None else float(sigma)
    if not (sigma > 0 and math.isfinite(sigma)):
        raise ValueError(f"sigma must be positive, got {sigma!r}")
    data = _check_image(image).astype(np.float64)
    radius = max(1, int(math.ceil(4.0 * sigma)))
    taps = np.exp(-np.arange(-radius, radius + 1) ** 2 / (2.0 * sigma ** 2))
    taps /= taps.sum()
    for axis in (0, 1):
        n = data.shape[axis]
        pad = [(0, 0)] * data.ndim
        pad[axis] = (radius, radius)
        padded = np.pad(data, pad, mode="symmetric")
        window = [slice(None)] * data.ndim
        out = np.zeros_like(data)
        for k, t in enumerate(taps):
            window[axis] = slice(k, k + n)
            out += t * padded[tuple(window)]
        data = out
    return data


def eye_mse(tone, halftone, *, sigma: float | None = None) -> float:
    """Mean squared error between a tone image and its halftone, as seen.

    Both are blurred by the eye's Gaussian (:func:`eye_filter`, σ from
    :func:`eye_sigma` by default) before the squared differences are
    averaged over pixels and channels. Pass both in the same tone space.

    Examples
    --------
    >>> ramp = np.tile(np.linspace(0.0, 1.0, 64), (64, 1))
    >>> bool(eye_mse(ramp, threshold(ramp)) > 10 * eye_mse(ramp, error_diffusion(ramp)))
    True
    """
    a = np.clip(_check_image(tone).astype(np.float64), 0.0, 1.0)
    b = _check_image(halftone, "halftone").astype(np.float64)
    if a.shape != b.shape:
        raise ValueError(f"tone {a.shape} and halftone {b.shape} differ in shape")
    return float(np.mean(eye_filter(a - b, sigma) ** 2))


def radial_power_spectrum(image) -> tuple[np.ndarray, np.ndarray]:
    """Radially averaged power spectrum (RAPSD, Ulichney 1987) of an image.

    The periodogram abs(DFT(image - mean))² / (H·W) is averaged over annuli of
    width 1/N cycles per pixel (N = min(H, W)) centred on k/N, k = 1 … N/2.
    White noise of variance v has a flat spectrum at v; a blue-noise pattern
    has little power at low frequencies. Divide by the variance g(1 - g) of
    a binary pattern of mean g to compare patterns of different grey levels.

    Parameters
    ----------
    image : array_like, (H, W)
        A halftone or dither matrix (one channel).

    Returns
    -------
    frequency, power : numpy.ndarray
        Annulus centres in cycles per pixel and the mean power in each.

    Examples
    --------
    >>> f, p = radial_power_spectrum(np.indices((8, 8)).sum(axis=0) % 2)
    >>> f.tolist()
    [0.125, 0.25, 0.375, 0.5]
    >>> p.round(3).tolist()   # a checkerboard: all its power is at the corner, f = 0.71
    [0.0, 0.0, 0.0, 0.0]
    """
    data = _check_image(np.asarray(image, dtype=np.float64), "spectrum")
    if data.ndim != 2:
        raise ValueError(f"radial_power_spectrum takes one channel (H, W), got shape {data.shape}")
    h, w = data.shape
    if min(h, w) < 2:
        raise ValueError(f"image too small for a spectrum: {data.shape}")
    power = np.abs(np.fft.fft2(data - data.mean())) ** 2 / data.size
    radius = np.hypot(*np.meshgrid(np.fft.fftfreq(h), np.fft.fftfreq(w), indexing="ij"))
    n = min(h, w)
    annulus = np.rint(radius * n).astype(np.int64).ravel()
    count = np.bincount(annulus)
    total = np.bincount(annulus, weights=power.ravel())
    k = np.arange(1, n // 2 + 1)
    return k / n, total[k] / np.maximum(count[k], 1)


def compare_methods(tone, *, levels: int = 2, serpentine: bool = False, sigma: float | None = None,
                    seed: int = 0, methods=METHODS) -> list[tuple[str, np.ndarray, float]]:
    """Halftone one tone image by several methods and score each.

    Returns ``[(method, halftone, eye_mse), ...]`` in the order of ``methods``
    (defaults: Bayer 8 × 8, blue noise 64 × 64).

    Examples
    --------
    >>> ramp = np.tile(np.linspace(0.0, 1.0, 64), (16, 1))
    >>> [(name, round(mse, 4)) for name, _, mse in compare_methods(ramp, methods=("threshold", "stucki"))]
    [('threshold', 0.0678), ('stucki', 0.0008)]
    """
    tone = _check_image(tone)
    results = []
    for method in methods:
        # linear=False with color="channels" leaves a tone image of either space as it is
        out = halftone(tone, method, linear=False, levels=levels, serpentine=serpentine,
                       color="channels", seed=seed)
        results.append((method, out, eye_mse(tone, out, sigma=sigma)))
    return results


#: Tiles of a methods sheet are shown 1:1 (resampling would alias the dot
#: patterns): larger images are cropped to their central square of this side.
SHEET_TILE = 512


def _central_crop(shape: tuple[int, int], side: int) -> tuple[slice, slice]:
    return tuple(slice(max(0, (n - side) // 2), max(0, (n - side) // 2) + min(n, side)) for n in shape)


def methods_sheet(tone, *, levels: int = 2, serpentine: bool = False, sigma: float | None = None,
                  seed: int = 0, space: str = "display", tile: int = SHEET_TILE):
    """A contact sheet of ``tone`` and its halftone by every method, each
    labelled with its eye-filtered MSE (computed on the whole image).

    Returns ``(sheet, results)``: an 8-bit (H, W, 3) sheet for
    :func:`pbrmodels.images.imaging.write_png` and :func:`compare_methods`' list.
    ``space`` says how ``tone`` is encoded (see :func:`to_tone`).
    """
    from pbrmodels.images.imaging import contact_sheet

    tone = _check_image(tone)
    results = compare_methods(tone, levels=levels, serpentine=serpentine, sigma=sigma, seed=seed)
    crop = _central_crop(tone.shape[:2], tile)
    tiles = [tone[crop]] + [out[crop] for _, out, _ in results]
    order = ", serpentine" if serpentine else ""
    labels = [f"original ({space})\n{levels} levels{order}"]
    for name, _, mse in results:
        side = DEFAULT_MATRIX_SIZE.get(name)
        labels.append(f"{name}{f' {side}x{side}' if side else ''}\neye-MSE {mse:.2e}")
    sheet = contact_sheet(tiles, labels, columns=5, linear=space == "linear", label_height=30)
    return sheet, results
