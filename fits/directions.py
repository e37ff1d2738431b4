"""The fixed, documented set of direction pairs a reference is sampled at.

Every fit compares the model with the reference at the same pairs
(wi, wo) in Mitsuba's local frame (normal +z, ``wi`` the viewer, ``wo`` the
light). The set is deterministic (no random numbers), versioned by
:data:`SAMPLE_SET_VERSION`, and made of two parts for each incident
direction:

``hemisphere``
    outgoing directions stratified over the hemisphere: ``N_Z × N_PHI``
    cells of equal solid angle (uniform in cos θo and in φo), one direction
    at each cell's centre;
``peak``
    dense samples around the specular peak: half vectors h on rings of
    geometrically growing θh (from :data:`PEAK_THETA_H` [0] to [1]
    radians, plus h = n itself) and ``PEAK_PHI`` azimuths, mirrored into
    wo = 2(wi·h)h − wi. Directions below the horizon are dropped.

Incident directions lie in the xz-plane (φi = 0) at the polar angles
:data:`THETA_I_DEG`, from normal incidence to 88°. Every reference the fits
accept is isotropic, so its BRDF is symmetric about the plane of incidence:
both parts cover only φo ∈ [0, π] (the half that y ≥ 0 spans).

Weights
-------
Each pair carries a quadrature weight ``weight`` such that
Σ weight·g ≈ ∫∫ g dωo dωi (dωi restricted to the isotropic slice: the band
solid angle 2π (cos a − cos b) of the θi cell around each incident angle).
The two parts partition the hemisphere: the peak part tiles the region
θh < PEAK_THETA_H[1] exactly, each peak direction weighted by the solid
angle of its cell in wo (4 (wi·h) times its area in h); a hemisphere
direction is weighted by the part of its cell that lies outside that region
(estimated on an 8 × 8 sub-grid), and dropped when none does. So the peak
is resolved finely without being over-counted, and Σ weight·cos θo
integrates to π per incident direction (tested).

The measurement's own bins
--------------------------
:func:`measured_directions` is the set ``--sample-set measured`` fits on
(the default for ``merl`` references): one pair per bin of the MERL table
(:mod:`pbrmodels.measured`) at the bin's centre with φh = 0, weighted by the
bin's measure in dωi dωo (:func:`pbrmodels.measured.bin_solid_angles`), with
the pairs whose θi or θo reach the cut-off (80°, as Ngan et al. 2005) left
out. The cosine weighting of Ngan et al. is the ``ngan`` loss's cos θo
factor. Which bins a material measured is the reference's business: its
samples are NaN where a bin is not measured, and the solver gives those
pairs zero weight, so one set serves every MERL file.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

#: Bump whenever the pairs or weights change: it keys the reference cache.
SAMPLE_SET_VERSION = 1
#: Polar angles of the incident (viewer) direction, in degrees.
THETA_I_DEG = (0.0, 15.0, 30.0, 45.0, 55.0, 65.0, 72.0, 78.0, 83.0, 88.0)
#: Hemisphere part: cells uniform in cos θo × cells uniform in φo ∈ [0, π].
N_Z, N_PHI = 24, 24
#: Peak part: θh ring edges grow geometrically over this range (radians).
PEAK_THETA_H = (0.002, 1.2)
PEAK_RINGS, PEAK_PHI = 48, 12


@dataclass(frozen=True)
class DirectionSet:
    """Direction pairs with quadrature weights (NumPy float64).

    Attributes
    ----------
    wi, wo : (N, 3) unit vectors, both above the surface (z > 0).
    weight : (N,) quadrature weights, Σ weight·g ≈ ∫∫ g dωo dωi.
    theta_i : (N,) polar angle of ``wi`` in radians.
    part : (N,) 0 for the hemisphere part, 1 for the peak part, 2 for the
        plane-of-incidence set, 3 for the measured set.
    name : which set (``"default"``, ``"plane"``, ``"measured"``); with
        ``version`` it keys the reference cache.
    version : the sample-set version the pairs were built with.
    bins : for the measured set, the flat MERL index of each pair's bin
        (:func:`pbrmodels.measured.merl_index`); ``None`` otherwise.
    """

    wi: np.ndarray
    wo: np.ndarray
    weight: np.ndarray
    theta_i: np.ndarray
    part: np.ndarray
    name: str = "default"
    version: int = SAMPLE_SET_VERSION
    bins: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.weight)

    @property
    def cos_theta_o(self) -> np.ndarray:
        return self.wo[:, 2]


def _theta_i_cells(theta_i: np.ndarray) -> np.ndarray:
    """Band solid angles 2π (cos a − cos b) of the cells around each θi,
    the cell edges being the midpoints between consecutive angles."""
    edges = np.concatenate([[0.0], 0.5 * (theta_i[1:] + theta_i[:-1]), [0.5 * np.pi]])
    return 2.0 * np.pi * (np.cos(edges[:-1]) - np.cos(edges[1:]))


def _spherical(theta, phi):
    s = np.sin(theta)
    return np.stack([s * np.cos(phi), s * np.sin(phi), np.cos(theta)], axis=-1)


def _cell_grid(z_edges, phi_edges, sub: int):
    """Equal-area cells between the given cos θ and φ edges: their centres
    (C, 3), a ``sub`` × ``sub`` grid of equal-area points in each
    (C, sub², 3), and their solid angles (C,)."""
    z0, p0 = (a.ravel() for a in np.meshgrid(z_edges[:-1], phi_edges[:-1], indexing="ij"))
    z1, p1 = (a.ravel() for a in np.meshgrid(z_edges[1:], phi_edges[1:], indexing="ij"))
    t = (np.arange(sub) + 0.5) / sub
    zs = z0[:, None, None] + (z1 - z0)[:, None, None] * t[None, :, None]
    ps = p0[:, None, None] + (p1 - p0)[:, None, None] * t[None, None, :]
    zs, ps = np.broadcast_arrays(zs, ps)
    points = _spherical(np.arccos(np.clip(zs, -1, 1)), ps).reshape(len(z0), sub * sub, 3)
    # Centre of the cell in solid angle: its median in cos θ and φ.
    centres = _spherical(np.arccos(0.5 * (z0 + z1)), 0.5 * (p0 + p1))
    return centres, points, np.abs(z1 - z0) * (p1 - p0)


def _peak_cells(sub: int):
    """Half-vector cells of the peak part: the cap θh < e0 as one cell over
    φ ∈ [0, π], then PEAK_RINGS geometric rings of PEAK_PHI cells."""
    lo, hi = PEAK_THETA_H
    edges = np.concatenate([[0.0], np.geomspace(lo, hi, PEAK_RINGS + 1)])
    cap = _cell_grid(np.cos(edges[:2]), np.array([0.0, np.pi]), sub)
    rings = _cell_grid(np.cos(edges[1:]), np.linspace(0.0, np.pi, PEAK_PHI + 1), sub)
    centres, points, areas = (np.concatenate(pair) for pair in zip(cap, rings))
    centres[0] = (0.0, 0.0, 1.0)  # the cap's direction is the normal itself
    return edges, centres, points, areas


def _peak_cell_index(h: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Index of the peak cell holding half vector h (y ≥ 0), −1 outside."""
    theta = np.arctan2(np.hypot(h[..., 0], h[..., 1]), h[..., 2])
    phi = np.arctan2(h[..., 1], h[..., 0])
    ring = np.searchsorted(edges, theta, side="right") - 1
    column = np.clip((phi / (np.pi / PEAK_PHI)).astype(int), 0, PEAK_PHI - 1)
    index = np.where(ring == 0, 0, 1 + (ring - 1) * PEAK_PHI + column)
    return np.where(ring < len(edges) - 1, index, -1)


def _normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@functools.lru_cache(maxsize=None)
def default_directions(sub: int = 8) -> DirectionSet:
    """The documented sample set of the fits (see the module docstring).

    ``sub`` is the sub-grid size the cell weights are estimated on.
    """
    theta_i = np.radians(np.asarray(THETA_I_DEG))
    band = _theta_i_cells(theta_i)
    hemi, hemi_points, hemi_area = _cell_grid(
        np.linspace(1.0, 0.0, N_Z + 1), np.linspace(0.0, np.pi, N_PHI + 1), sub)
    edges, half, half_points, half_area = _peak_cells(sub)

    wis, wos, weights, thetas, parts = [], [], [], [], []
    for t, cell in zip(theta_i, band):
        wi = _spherical(t, 0.0)
        # Peak part: wo = reflect(wi, h), dωo = 4 (wi·h) dωh; a cell is kept
        # when its centre is above the horizon, weighted by its sub-cells
        # that are.
        peak = 2.0 * (half @ wi)[:, None] * half - wi
        kept = peak[:, 2] > 1e-6
        cos_ih = half_points @ wi
        above = (2.0 * cos_ih * half_points[..., 2] - wi[2]) > 0
        w_peak = 4.0 * half_area * np.mean(np.where(above, cos_ih, 0.0), axis=1)
        # Hemisphere part: only the solid angle that no kept peak cell covers.
        owner = _peak_cell_index(_normalize(hemi_points + wi), edges)
        covered = (owner >= 0) & kept[np.maximum(owner, 0)]
        w_hemi = hemi_area * np.mean(~covered, axis=1)
        hemi_keep = w_hemi > 0

        wo = np.concatenate([hemi[hemi_keep], peak[kept]])
        wis.append(np.broadcast_to(wi, wo.shape).copy())
        wos.append(wo)
        weights.append(cell * np.concatenate([w_hemi[hemi_keep], w_peak[kept]]))
        thetas.append(np.full(len(wo), t))
        parts.append(np.repeat(np.array([0, 1], np.int8), [hemi_keep.sum(), kept.sum()]))
    return DirectionSet(
        wi=np.concatenate(wis), wo=np.concatenate(wos), weight=np.concatenate(weights),
        theta_i=np.concatenate(thetas), part=np.concatenate(parts),
    )


#: Spacing of the plane-of-incidence set, in degrees.
PLANE_STEP_DEG = 0.5


@functools.lru_cache(maxsize=None)
def plane_of_incidence_directions() -> DirectionSet:
    """Directions in the plane of incidence only: for each θi of
    :data:`THETA_I_DEG`, wo = (−sin t, 0, cos t) for signed angles t every
    :data:`PLANE_STEP_DEG` degrees in (−90°, 90°) (t = θi is the mirror
    direction). Weights: the θi band solid angle times dt.

    The set behind the lobe plots, and behind the one correspondence that
    is stated in the plane of incidence (Phong n ≈ Blinn-Phong n / 4).
    """
    theta_i = np.radians(np.asarray(THETA_I_DEG))
    band = _theta_i_cells(theta_i)
    step = np.radians(PLANE_STEP_DEG)
    t = np.arange(-90.0 + 0.5 * PLANE_STEP_DEG, 90.0, PLANE_STEP_DEG)
    t = np.radians(t)
    wo = np.stack([-np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)
    count = len(theta_i)
    return DirectionSet(
        wi=np.repeat(_spherical(theta_i, np.zeros_like(theta_i)), len(t), axis=0),
        wo=np.tile(wo, (count, 1)),
        weight=np.repeat(band, len(t)) * step,
        theta_i=np.repeat(theta_i, len(t)),
        part=np.full(count * len(t), 2, np.int8),
        name="plane",
    )


#: Names ``--sample-set`` accepts.
SAMPLE_SETS = ("default", "measured")


@functools.lru_cache(maxsize=4)
def measured_directions(max_theta_deg: float = 80.0) -> DirectionSet:
    """The MERL table's own bins as a sample set (see the module docstring).

    Parameters
    ----------
    max_theta_deg : float
        Pairs whose θi or θo is at or beyond this polar angle are left out
        (Ngan et al. 2005 cut at 80°).

    Returns
    -------
    DirectionSet
        ``name`` ``"measured"``, ``bins`` the flat MERL index of each pair,
        ``weight`` the bin measure (sr²) and ``theta_i`` the polar angle of
        ``wi``. About 0.9 M of the 1.46 M bins at 80°.
    """
    from pbrmodels import measured

    limit = np.cos(np.radians(max_theta_deg))
    wi, wo = measured.bin_centre_directions()  # = directions_from_half_diff(*bin_centres()), bit for bit
    keep = np.flatnonzero((wi[:, 2] > limit) & (wo[:, 2] > limit))
    weight = measured.bin_solid_angles().reshape(-1)[keep]
    wi, wo = wi[keep], wo[keep]
    return DirectionSet(
        wi=wi, wo=wo, weight=weight, theta_i=np.arccos(np.clip(wi[:, 2], -1.0, 1.0)),
        part=np.full(len(keep), 3, np.int8), name="measured", bins=keep,
    )


def sample_set(name: str, max_theta_deg: float = 80.0) -> DirectionSet:
    """The sample set called ``name`` (:data:`SAMPLE_SETS`); ``max_theta_deg``
    is the measured set's cut-off."""
    if name == "default":
        return default_directions()
    if name == "measured":
        return measured_directions(float(max_theta_deg))
    from pbrmodels.base.errors import UserError

    raise UserError(f"unknown sample set {name!r}; choose from {', '.join(SAMPLE_SETS)}")
