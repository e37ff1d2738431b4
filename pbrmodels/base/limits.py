"""Bounds on what a user may ask for, checked before any work starts.

Every command that takes a seed, a sample count, a pass or step count or an
image size checks it here, so that the same mistake gets the same one-line
message everywhere and nothing absurd reaches Dr.Jit, Mitsuba or JAX. Each
validator returns the checked value (converted to ``int`` or ``float``) or
raises :class:`~pbrmodels.base.errors.UserError` naming the option, the value
given and the allowed range.

How to use them (new commands and options, please do the same)::

    from pbrmodels.base import limits

    def run(args):
        seed = limits.seed(args.seed)                          # [0, 2**32)
        spp = limits.spp(args.spp)                             # [1, MAX_SPP]
        workers = limits.positive_int(args.workers, "--workers", maximum=256)
        tol = limits.positive_float(args.tolerance, "--tolerance")
        target = limits.target_error(args.target_error)        # None or (0, 1)
        cap = limits.max_spp(args.max_spp)                     # None or [1, MAX_SPP], ints only
        width, height = limits.resolution(args.resolution)     # each in [1, MAX_SIDE]
        limits.check_image_memory(width, height, channels=5)   # against free memory

integrator parameters that multiply the work (``max_depth``,
``shading_samples`` ..., :data:`INTEGRATOR_COUNTS`) with
:func:`check_integrator` (a ``load_dict`` dictionary; done by
:func:`pbrmodels.rendering.render.load_integrator`) and
:func:`pbrmodels.scenes.files.check_scene_integrators` (an XML scene's
``<integrator>`` elements; done by :func:`pbrmodels.rendering.render.load_scene`),
and inside library code that learns a size late (an XML film's resolution
after ``-D resx=...``), :func:`check_render` before ``mi.render``:
:func:`pbrmodels.rendering.render.render_scene` already calls it, so every command
that renders through it is covered.

Argparse ``type=`` functions (:func:`seed_type`, :func:`spp_type`,
:func:`positive_int_type`) give the same checks at parse time, reported by
the CLI as one line.
"""

from __future__ import annotations

import math
import numbers

from pbrmodels.base.errors import UserError

#: Seeds are 32-bit: Mitsuba's samplers hash them with ``sample_tea_32``.
SEED_LIMIT = 2**32
#: Samples per pixel beyond which a render would take days on any machine.
MAX_SPP = 2**24
#: The largest image side accepted (a 65536 × 65536 float32 RGB image is 48 GiB).
MAX_SIDE = 2**16
#: Dr.Jit arrays hold at most 2**32 - 1 entries; one ``mi.render`` call
#: traces ``pixels × spp`` samples in one wavefront.
MAX_WAVEFRONT = 2**32 - 1
#: Bytes per pixel and channel a render needs at peak (float32 film
#: accumulator, weights and output tensor; float64 pass sums in NumPy).
BYTES_PER_CHANNEL = 4 * 3 + 8 * 2
#: Fraction of the available memory a single image may take (the rest: the scene, Dr.Jit, JAX).
MEMORY_FRACTION = 0.8


def _integer(value, option: str) -> int:
    if isinstance(value, bool):
        raise UserError(f"{option} must be an integer, got {value!r}")
    if isinstance(value, float):
        if not (math.isfinite(value) and value == int(value)):
            raise UserError(f"{option} must be an integer, got {value!r}")
        return int(value)
    try:
        return int(str(value).strip(), 10) if isinstance(value, str) else int(value)
    except (TypeError, ValueError, OverflowError):
        raise UserError(f"{option} must be an integer, got {value!r}") from None


def integer(value, option: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int in [minimum, maximum] (either bound optional)."""
    number = _integer(value, option)
    if minimum == 1 and number < 1:
        raise UserError(f"{option} must be a positive integer, got {number}")
    if (minimum is not None and number < minimum) or (maximum is not None and number > maximum):
        lo = "-∞" if minimum is None else str(minimum)
        hi = "∞" if maximum is None else _big(maximum)
        raise UserError(f"{option} must be an integer in [{lo}, {hi}], got {_big(number)}")
    return number


def _big(number: int) -> str:
    if abs(number) >= 2**20:
        exponent = math.log2(abs(number)) if number else 0
        if exponent == int(exponent):
            return f"{number} (2^{int(exponent)})"
    return str(number)


def positive_int(value, option: str, *, maximum: int | None = None) -> int:
    """``value`` as an int in [1, maximum]."""
    return integer(value, option, minimum=1, maximum=maximum)


def seed(value, option: str = "--seed") -> int:
    """A sampler seed: an integer in [0, 2**32)."""
    return integer(value, option, minimum=0, maximum=SEED_LIMIT - 1)


def spp(value, option: str = "--spp", *, maximum: int = MAX_SPP) -> int:
    """Samples per pixel: an integer in [1, :data:`MAX_SPP`]."""
    return positive_int(value, option, maximum=maximum)


def number(value, option: str, *, minimum: float | None = None, maximum: float | None = None,
           low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a finite float in the interval given (closed unless ``low_open`` / ``high_open``)."""
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise UserError(f"{option} must be a number, got {value!r}") from None
    bad = not math.isfinite(x)
    if minimum is not None:
        bad |= x <= minimum if low_open else x < minimum
    if maximum is not None:
        bad |= x >= maximum if high_open else x > maximum
    if bad:
        lo = "(-∞" if minimum is None else f"{'(' if low_open else '['}{minimum:g}"
        hi = "∞)" if maximum is None else f"{maximum:g}{')' if high_open else ']'}"
        raise UserError(f"{option} must be a finite number in {lo}, {hi}, got {value!r}")
    return x


def positive_float(value, option: str, *, maximum: float | None = None) -> float:
    """``value`` as a finite float > 0 (and ≤ ``maximum``)."""
    return number(value, option, minimum=0.0, low_open=True, maximum=maximum)


# ---------------------------------------------------------------- convergence (library arguments too)
#
# These three also check what a library caller passes to
# :func:`pbrmodels.rendering.render.render_converged`, so they take Python numbers
# only: a string such as ``"0.1"`` or a float sample count such as ``4.0`` is
# refused (where :func:`spp` would convert them), and ``None`` means "no
# bound" and is returned as it is.

def target_error(value, option: str = "--target-error") -> float | None:
    """``None`` or a relative error strictly between 0 and 1, as a float.

    Examples
    --------
    >>> target_error(0.01), target_error(None)
    (0.01, None)
    >>> target_error(1)
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --target-error is a relative error between 0 and 1 (exclusive), got 1
    """
    if value is None:
        return None
    if not (_is_real(value) and 0.0 < value < 1.0):
        raise UserError(f"{option} is a relative error between 0 and 1 (exclusive), got {_shown(value)}")
    return float(value)


def max_time(value, option: str = "--max-time") -> float | None:
    """``None`` or a positive, finite number of seconds, as a float."""
    if value is None:
        return None
    if not (_is_real(value) and 0.0 < value < math.inf):
        raise UserError(f"{option} must be a positive number of seconds, got {_shown(value)}")
    return float(value)


def max_spp(value, option: str = "--max-spp", *, maximum: int = MAX_SPP) -> int | None:
    """``None`` or samples per pixel: an ``int`` (or NumPy integer) in [1, :data:`MAX_SPP`].

    Unlike :func:`spp`, ``4.0`` and ``"4"`` are refused: a library caller who
    passes a float has computed a sample count that may not be whole.

    Examples
    --------
    >>> max_spp(256), max_spp(None)
    (256, None)
    >>> max_spp(4.0)
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --max-spp must be a positive integer, got 4.0
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value <= 0:
        raise UserError(f"{option} must be a positive integer, got {_shown(value)}")
    return positive_int(int(value), option, maximum=maximum)


def _shown(value) -> str:
    """A number as the user wrote it (``4.0``, not ``np.float64(4.0)``), anything else as its repr."""
    return str(value) if isinstance(value, numbers.Number) else repr(value)


def _is_real(value) -> bool:
    """A real number (Python or NumPy), not a bool and not a string."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def resolution(size, option: str = "--resolution", *, maximum: int = MAX_SIDE) -> tuple[int, int]:
    """``(width, height)``, each an integer in [1, :data:`MAX_SIDE`]."""
    try:
        width, height = size
    except (TypeError, ValueError):
        raise UserError(f"{option} needs two integers W H, got {size!r}") from None
    return (positive_int(width, f"{option} width", maximum=maximum),
            positive_int(height, f"{option} height", maximum=maximum))


# ---------------------------------------------------------------- memory

def available_memory() -> int:
    """Bytes this process may still allocate: the smaller of the system's
    ``MemAvailable`` and the cgroup's limit minus its usage (Linux); 16 GiB
    where neither can be read."""
    candidates = []
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    candidates.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    for limit_file, usage_file in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                                   ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                                    "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit_file) as f:
                text = f.read().strip()
            if text != "max" and int(text) < 2**60:
                with open(usage_file) as f:
                    candidates.append(max(0, int(text) - int(f.read().strip())))
                break
        except (OSError, ValueError):
            continue
    return min(candidates) if candidates else 16 * 2**30


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**28 else f"{n / 2**20:.0f} MiB"


def check_image_memory(width: int, height: int, channels: int = 3, *, what: str = "the image",
                       bytes_per_channel: int = BYTES_PER_CHANNEL) -> int:
    """Raise :class:`UserError` unless a ``width × height × channels`` image
    (``bytes_per_channel`` bytes each, at peak) fits in
    :data:`MEMORY_FRACTION` of :func:`available_memory`. Returns the bytes needed."""
    pixels = int(width) * int(height)
    if pixels > MAX_WAVEFRONT:
        raise UserError(f"{what} of {width}×{height} pixels has more than 2^32 pixels, "
                        "more than Dr.Jit can address")
    need = pixels * int(channels) * int(bytes_per_channel)
    have = available_memory()
    if need > MEMORY_FRACTION * have:
        raise UserError(f"{what} of {width}×{height} pixels × {channels} channels needs about {_gib(need)}; "
                        f"this machine has {_gib(have)} available")
    return need


def check_render(width: int, height: int, spp: int, channels: int = 5, *, passes: bool = True) -> None:
    """Checks before a Mitsuba render of ``width × height`` at ``spp``: the
    sides and spp in range, the image in memory, and (when the render is a
    single ``mi.render`` call, ``passes`` false) the ``pixels × spp``
    wavefront within Dr.Jit's 2^32 entries."""
    integer(width, "the film width (the scene's resolution)", minimum=1, maximum=MAX_SIDE)
    integer(height, "the film height (the scene's resolution)", minimum=1, maximum=MAX_SIDE)
    spp_checked = positive_int(spp, "spp", maximum=MAX_SPP)
    check_image_memory(width, height, channels, what="the render")
    if not passes and int(width) * int(height) * spp_checked > MAX_WAVEFRONT:
        raise UserError(f"{width}×{height} pixels at {spp_checked} spp is more than 2^32 samples in one "
                        "render call; use fewer spp or a smaller image")


# ---------------------------------------------------------------- integrator parameters

#: The longest path an integrator may be asked for (``max_depth``, ``rr_depth``): every bounce
#: is one more pass over the wavefront, and beyond a few hundred no scene shows a difference.
MAX_DEPTH = 1024
#: The most samples an integrator may draw per shading point (``shading_samples``,
#: ``emitter_samples``, ``bsdf_samples``): each multiplies the whole render's work.
MAX_SHADING_SAMPLES = 2**12

#: Integrator parameters that multiply a render's work, whichever integrator has them
#: (Mitsuba's path, volpath, prb*, ptracer, direct, ao, direct_projective ...; ours: ao):
#: name → (smallest, largest) allowed, and what the smallest special value means.
INTEGRATOR_COUNTS = {
    "max_depth": (-1, MAX_DEPTH),            # -1: unlimited (Russian roulette ends the paths)
    "rr_depth": (1, MAX_DEPTH),
    "shading_samples": (1, MAX_SHADING_SAMPLES),
    "emitter_samples": (0, MAX_SHADING_SAMPLES),
    "bsdf_samples": (0, MAX_SHADING_SAMPLES),
    "samples_per_pass": (-1, MAX_SPP),       # ptracer; -1: every sample in one pass
    "sppc": (0, MAX_SPP),                    # direct_projective / prb_projective: spp of each term
    "sppp": (0, MAX_SPP),
    "sppi": (0, MAX_SPP),
}


def integrator_count(name: str, value, where: str = "the integrator") -> int:
    """An integrator parameter of :data:`INTEGRATOR_COUNTS` checked against its range.

    Examples
    --------
    >>> integrator_count("max_depth", -1)
    -1
    >>> integrator_count("shading_samples", 10**6, "--integrator")
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --integrator: shading_samples must be an integer in [1, 4096], got 1000000
    """
    low, high = INTEGRATOR_COUNTS[name]
    return integer(value, f"{where}: {name}", minimum=low, maximum=high)


def check_integrator(spec, where: str = "--integrator") -> None:
    """Check every count of :data:`INTEGRATOR_COUNTS` in an integrator's
    ``load_dict`` dictionary, nested integrators (``aov``, ``moment`` ...) included.

    Examples
    --------
    >>> check_integrator({"type": "aov", "aovs": "dd:depth", "integrator": {"type": "path", "max_depth": 8}})
    >>> check_integrator({"type": "path", "max_depth": 10**9})
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --integrator: max_depth must be an integer in [-1, 1024], got 1000000000
    """
    if not isinstance(spec, dict):
        return
    for key, value in spec.items():
        if key in INTEGRATOR_COUNTS:
            integrator_count(key, value, where)
        elif isinstance(value, dict) and value.get("type") is not None:
            check_integrator(value, f"{where}, nested {value['type']!r}")


# ---------------------------------------------------------------- argparse types

def _argparse_type(check, name: str):
    import argparse

    def convert(text):
        try:
            return check(text)
        except UserError as error:
            raise argparse.ArgumentTypeError(str(error)) from None

    convert.__name__ = name
    return convert


def seed_type(option: str = "--seed"):
    """An argparse ``type=`` that accepts a seed in [0, 2**32)."""
    return _argparse_type(lambda text: seed(text, option), "seed")


def spp_type(option: str = "--spp"):
    """An argparse ``type=`` that accepts samples per pixel in [1, MAX_SPP]."""
    return _argparse_type(lambda text: spp(text, option), "spp")


def positive_int_type(option: str, maximum: int | None = None):
    """An argparse ``type=`` that accepts an integer in [1, maximum]."""
    return _argparse_type(lambda text: positive_int(text, option, maximum=maximum), "positive int")

