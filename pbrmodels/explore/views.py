"""What the explorer's plots show, computed on the server (no Bokeh here).

Three views of a BRDF f at the incident angle θi, each a small fixed set
of direction pairs evaluated in one batch (the model with
:func:`~pbrmodels.explore.model.model_brdf`, the reference with Mitsuba):

lobe
    f·cos θo in the plane of incidence, θo ∈ [−90°, 90°], negative on the
    side of the mirror direction (as :func:`pbrmodels.validation.lobes.plane_of_incidence`);
hemisphere
    f·cos θo over the whole hemisphere of outgoing directions, in the
    Lambert azimuthal equal-area projection: a point at radius r (the
    horizon at r = 1) and angle φ is the direction θo = 2 asin(r/√2), φo,
    so equal areas of the picture are equal solid angles;
albedo
    the directional albedo ρ(θi) = ∫ f cos θo dωo against θi, by the
    midpoint rule on :mod:`pbrmodels.validation.albedo`'s grid about the
    mirror direction (fine where a lobe peaks).

Plot values are the luminance Y of linear sRGB (Rec. 709 weights) or one
channel (:func:`channel`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

#: Points of the plane-of-incidence lobe.
LOBE_POINTS = 361
#: Pixels across the equal-area hemisphere image.
HEMISPHERE_PIXELS = 72
#: Incident angles of the albedo curve (degrees) and its quadrature grid (θ′ rows, φ′ columns).
ALBEDO_ANGLES = tuple(float(a) for a in np.linspace(0.0, 88.0, 23))
ALBEDO_GRID = (96, 48)
#: Rec. 709 luminance of linear sRGB.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
#: Channels a plot can show.
CHANNEL_NAMES = ("Y", "R", "G", "B")


def incident(theta_i_deg: float) -> np.ndarray:
    """wi (3,) at polar angle θi in the plane of incidence (xz, φi = 0)."""
    t = math.radians(theta_i_deg)
    return np.array([math.sin(t), 0.0, math.cos(t)])


def lobe_directions(theta_i_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θo in degrees (L,), wi (L, 3), wo (L, 3)) along the plane of incidence."""
    theta_o = np.linspace(-90.0, 90.0, LOBE_POINTS)
    t = np.radians(theta_o)
    wo = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], 1)
    return theta_o, np.broadcast_to(incident(theta_i_deg), wo.shape), wo


@functools.lru_cache(maxsize=2)
def equal_area_grid(pixels: int = HEMISPHERE_PIXELS) -> tuple[np.ndarray, np.ndarray]:
    """(inside (P, P) bool, wo (M, 3) of the pixels inside the disc), row 0
    at the bottom (y = −1), column 0 at x = −1: the Lambert azimuthal
    equal-area projection of the upper hemisphere onto the unit disc."""
    c = (np.arange(pixels) + 0.5) / pixels * 2.0 - 1.0
    x, y = np.meshgrid(c, c)
    r = np.hypot(x, y)
    inside = r < 1.0
    theta = 2.0 * np.arcsin(np.minimum(r, 1.0) / math.sqrt(2.0))
    phi = np.arctan2(y, x)
    wo = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    inside.setflags(write=False)
    return inside, wo[inside]


def hemisphere_directions(theta_i_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(wi (M, 3), wo (M, 3)) of the equal-area image's pixels."""
    _, wo = equal_area_grid()
    return np.broadcast_to(incident(theta_i_deg), wo.shape), wo


@functools.lru_cache(maxsize=1)
def albedo_directions() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(wi (A·G, 3), wo (A·G, 3), weight (A·G,), angle index (A·G,)) of the
    albedo quadrature at :data:`ALBEDO_ANGLES` (directions below the horizon left out)."""
    from pbrmodels.validation.albedo import _polar_grid, mirror_frame

    local, weight = _polar_grid(*ALBEDO_GRID)
    wis, wos, weights, index = [], [], [], []
    for a, theta in enumerate(ALBEDO_ANGLES):
        wi = incident(theta)
        frame = mirror_frame(wi)
        wo = local[:, 0:1] * frame[0] + local[:, 1:2] * frame[1] + local[:, 2:3] * frame[2]
        keep = wo[:, 2] > 0
        wos.append(wo[keep])
        wis.append(np.broadcast_to(wi, (int(keep.sum()), 3)))
        weights.append(weight[keep])
        index.append(np.full(int(keep.sum()), a))
    return np.concatenate(wis), np.concatenate(wos), np.concatenate(weights), np.concatenate(index)


@dataclass(frozen=True)
class Probe:
    """Every direction pair of the views at one θi, in one batch, and where each view's part lies."""

    theta_i_deg: float
    wi: np.ndarray
    wo: np.ndarray
    lobe: slice
    hemisphere: slice
    albedo: slice

    @property
    def theta_o_deg(self) -> np.ndarray:
        return np.linspace(-90.0, 90.0, LOBE_POINTS)


@functools.lru_cache(maxsize=8)
def probe(theta_i_deg: float, *, albedo: bool = True) -> Probe:
    """The direction pairs of :class:`Views` at ``theta_i_deg`` (the albedo
    part, which does not depend on θi, only when ``albedo``)."""
    _, lwi, lwo = lobe_directions(theta_i_deg)
    hwi, hwo = hemisphere_directions(theta_i_deg)
    parts_wi, parts_wo = [lwi, hwi], [lwo, hwo]
    n_lobe, n_hemi = len(lwo), len(hwo)
    n_albedo = 0
    if albedo:
        awi, awo, _, _ = albedo_directions()
        parts_wi.append(awi)
        parts_wo.append(awo)
        n_albedo = len(awo)
    return Probe(theta_i_deg, np.concatenate(parts_wi).astype(np.float32), np.concatenate(parts_wo).astype(np.float32),
                 slice(0, n_lobe), slice(n_lobe, n_lobe + n_hemi),
                 slice(n_lobe + n_hemi, n_lobe + n_hemi + n_albedo))


@dataclass(frozen=True)
class Views:
    """One BRDF's views at one θi (RGB, float64).

    ``lobe`` (L, 3) f·cos θo at ``theta_o_deg``; ``hemisphere`` (P, P, 3)
    f·cos θo, NaN outside the disc; ``albedo`` (A, 3) at
    :data:`ALBEDO_ANGLES` (``None`` when not computed)."""

    theta_i_deg: float
    theta_o_deg: np.ndarray
    lobe: np.ndarray
    hemisphere: np.ndarray
    albedo: np.ndarray | None


def views_of(f: np.ndarray, p: Probe) -> Views:
    """The views from f (N, 3) evaluated at the probe's pairs."""
    cos_o = p.wo[:, 2].astype(np.float64)[:, None]
    value = f * np.maximum(cos_o, 0.0)
    inside, _ = equal_area_grid()
    image = np.full(inside.shape + (3,), np.nan)
    image[inside] = value[p.hemisphere]
    albedo = None
    if p.albedo.stop > p.albedo.start:
        _, _, weight, index = albedo_directions()
        starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])  # each angle's pairs are contiguous
        albedo = np.add.reduceat(value[p.albedo] * weight[:, None], starts, axis=0)
    return Views(p.theta_i_deg, p.theta_o_deg, value[p.lobe], image, albedo)


def channel(values: np.ndarray, name: str) -> np.ndarray:
    """One plotted channel of RGB ``values`` (..., 3): ``Y`` (luminance), ``R``, ``G`` or ``B``."""
    if name == "Y":
        return values @ LUMINANCE
    return values[..., "RGB".index(name)]


def polar_xy(theta_o_deg: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian points of a polar curve: θo from the normal (+y), negative to the left."""
    t = np.radians(theta_o_deg)
    return radius * np.sin(t), radius * np.cos(t)


#: Decades a log-scale polar plot spans below its largest value.
LOG_DECADES = 4


def log_radius(value: np.ndarray, top: float, decades: int = LOG_DECADES) -> np.ndarray:
    """Radius of a log-scale polar plot: log10(value / top) + decades, 0
    below ``decades`` decades under ``top`` (so the curve's peak is at radius ``decades``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.log10(np.maximum(value, 0.0) / top) + decades
    return np.clip(np.nan_to_num(r, nan=0.0, neginf=0.0), 0.0, None)
