"""``validation.json`` and ``index.html``: the report as data and as pictures.

The page shows what a reader looks at rather than reads: the albedo curves
(quadrature line, Monte-Carlo points with error bars, the line ρ = 1), the
χ² observed and expected histograms side by side with their difference (as
Mitsuba's ``chi2_data.py`` dump draws them), and polar plots of the lobe in
the plane of incidence.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pbrmodels.base.atomic import atomic_path, ensure_writable, transaction, write_text
from pbrmodels.validation.result import Report

CHANNEL_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _figure(*args, **kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.figure(*args, **kwargs)


def _save(fig, path: Path) -> str:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    return path.name


def plot_albedo(report: Report, path: Path) -> str | None:
    """Directional albedo against θi: quadrature lines, MC points (±3 standard errors), ρ = 1."""
    energy = next((c for c in report.checks if c.name == "energy" and "angles" in c.data), None)
    if energy is None:
        return None
    d = energy.data
    angles, q, mc, err = (np.asarray(d[k]) for k in ("angles", "quadrature", "mc", "mc_error"))
    fig = _figure(figsize=(7, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    grey = np.allclose(q, q[:, :1]) and np.allclose(mc, mc[:, :1])  # one curve says it all
    channels = 1 if grey else q.shape[1]
    for c in range(channels):
        colour = "k" if grey else CHANNEL_COLOURS[c % 3] if channels == 3 else f"C{c}"
        label = "all channels" if grey else "RGB"[c] if channels == 3 else f"channel {c}"
        ax.plot(angles, q[:, c], "-", color=colour, lw=1.5, label=f"{label}: quadrature of eval")
        ax.errorbar(angles, mc[:, c], yerr=3 * err[:, c], fmt="o", ms=4, color=colour, mfc="none",
                    label=f"{label}: mean sample weight (±3σ)")
    ax.axhline(1.0, color="0.3", ls="--", lw=1)
    ax.text(angles.min(), 1.0, " ρ = 1", va="bottom", color="0.3")
    top = max(1.05, float(np.nanmax(np.concatenate([q.ravel(), mc.ravel()]))) * 1.05)
    ax.set_ylim(0, top)
    ax.set_xlim(-2, 92)
    ax.set_xlabel("incident angle θi (degrees)")
    ax.set_ylabel("directional albedo ρ(θi)")
    ax.set_title("Directional albedo: the points must sit on the lines, below ρ = 1")
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.12, top=0.92)
    return _save(fig, path)


def plot_chi2(check, path: Path) -> str | None:
    """Observed histogram, expected counts and their difference, one χ² test."""
    if "histogram" not in check.data:
        return None
    hist, expected = np.asarray(check.data["histogram"]), np.asarray(check.data["expected"])
    rows, cols = hist.shape
    # a small lobe gets a second, zoomed row: the cells above 1 % of the peak, plus a margin
    r0, r1, c0, c1 = _lobe_window(np.maximum(hist, expected))
    zoom = (r1 - r0) * (c1 - c0) < 0.25 * rows * cols
    windows = [(0, rows, 0, cols)] + ([(r0, r1, c0, c1)] if zoom else [])
    fig = _figure(figsize=(12, 3.4 * len(windows)))
    for row, (r0, r1, c0, c1) in enumerate(windows):
        h, x = hist[r0:r1, c0:c1], expected[r0:r1, c0:c1]
        # Pearson residuals: about ±3 at most, without structure, when sample matches pdf
        diff = np.where(x > 0, (h - x) / np.sqrt(np.where(x > 0, x, 1.0)), np.where(h > 0, np.inf, 0.0))
        diff = np.clip(diff, -10, 10)
        vmax = float(max(h.max(), x.max(), 1e-12))
        limit = float(max(np.abs(diff).max(), 3.0))
        extent = (-180 + 360 * c0 / cols, -180 + 360 * c1 / cols, -1 + 2 * r0 / rows, -1 + 2 * r1 / rows)
        panels = (("observed (sample)", h, dict(vmin=0, vmax=vmax, cmap="viridis")),
                  ("expected (pdf)", x, dict(vmin=0, vmax=vmax, cmap="viridis")),
                  ("(observed − expected) / √expected", diff, dict(vmin=-limit, vmax=limit, cmap="coolwarm")))
        for i, (title, image, style) in enumerate(panels):
            ax = fig.add_subplot(len(windows), 3, 3 * row + i + 1)
            im = ax.imshow(image, origin="lower", aspect="auto", interpolation="nearest", extent=extent, **style)
            ax.set_title(title + (", zoomed" if row else ""), fontsize=10)
            ax.set_xlabel("φ′ (degrees; 0 and ±180 = horizon)")
            if i == 0:
                ax.set_ylabel("cos θ′ (pole +y)")
            fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03)
    verdict = "passed" if check.passed else "FAILED"
    p = check.data.get("p_value", math.nan)
    fig.suptitle(f"{check.name}: p = {p:.3g} ({verdict}); left and middle must look alike, right must be noise of "
                 "about ±3",
                 fontsize=10)
    # fixed margins: tight_layout costs most of a second a figure on a busy machine
    rows = len(windows)
    fig.subplots_adjust(left=0.06, right=0.95, bottom=0.14 / rows, top=1 - 0.19 / rows, wspace=0.35,
                        hspace=0.45)
    return _save(fig, path)


def _lobe_window(counts: np.ndarray, fraction: float = 1e-2, margin: int = 3):
    """(row0, row1, col0, col1): the box of cells above ``fraction`` of the peak, widened by ``margin``."""
    rows, cols = np.nonzero(counts > fraction * counts.max()) if counts.max() > 0 else ([], [])
    if len(rows) == 0:
        return 0, counts.shape[0], 0, counts.shape[1]
    return (max(0, rows.min() - margin), min(counts.shape[0], rows.max() + 1 + margin),
            max(0, cols.min() - margin), min(counts.shape[1], cols.max() + 1 + margin))


def plot_lobes(report: Report, path: Path) -> str | None:
    """f·cos θo in the plane of incidence, one polar plot per incident angle (normal up)."""
    if not report.lobes:
        return None
    fig = _figure(figsize=(4 * len(report.lobes), 3.0))
    for i, lobe in enumerate(report.lobes):
        ax = fig.add_subplot(1, len(report.lobes), i + 1, projection="polar")
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        theta_o = np.radians(np.asarray(lobe["theta_o"]))
        value = np.asarray(lobe["value"])
        value = value.mean(1) if value.ndim == 2 else value
        value = np.where(np.isfinite(value), value, 0.0)
        peak = float(value.max()) if value.max() > 0 else 1.0
        ax.plot(theta_o, value / peak, color="k", lw=1.5, label="f·cos θo (mean of channels)")
        pdf = np.where(np.isfinite(lobe["pdf"]), lobe["pdf"], 0.0)
        rho = float(np.mean(lobe.get("albedo", [1.0])))
        if np.max(pdf) > 0 and np.isfinite(rho):
            ax.plot(theta_o, np.minimum(pdf * rho / peak, 3.0), color="tab:orange", lw=1, ls="--",
                    label="pdf × albedo (on f·cos θo for a sampler proportional to it)")
        wi = math.radians(lobe["theta_i"])
        ax.annotate("", xy=(wi, 1.0), xytext=(0, 0), arrowprops=dict(arrowstyle="<-", color="tab:blue"))
        ax.plot([-wi], [1.0], "x", color="tab:blue")
        if abs(theta_o).max() <= math.pi / 2 + 1e-6:
            ax.set_thetamin(-90)
            ax.set_thetamax(90)
        ax.set_rticks([0.5, 1.0])
        ax.set_rlim(0, max(1.05, float(min(3.0, np.max(pdf) * rho / peak)) * 1.05) if np.isfinite(rho) else 1.05)
        ax.set_yticklabels([])
        ax.set_title(f"θi = {lobe['theta_i']:g}° (peak f·cos θo = {peak:.3g})", fontsize=10)
    handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.suptitle("Lobe in the plane of incidence (arrow: wi, ×: mirror direction; normalised to the peak of f·cos θo)",
                 fontsize=10)
    fig.subplots_adjust(left=0.03, right=0.97, bottom=0.12, top=0.8, wspace=0.25)
    return _save(fig, path)


def render_html(report: Report, images: dict) -> str:
    """The page: verdict, the table of checks, then the figures with what to look for
    (the template ``validation.html.j2``)."""
    from pbrmodels.templates import render

    def number(value: float, suffix: str = "", form: str = ".4g", missing: str = "–") -> str:
        return missing if math.isnan(value) else f"{value:{form}}{suffix}"

    rows = [{"check": c, "statistic": number(c.statistic), "threshold": number(c.threshold),
             "seconds": number(c.seconds, " s", ".1f", missing="")} for c in report.checks]
    banner = "every check passed" if report.passed else "FAILED: " + ", ".join(c.name for c in report.failures)
    return render("validation.html.j2", report=report, images=images, rows=rows, banner=banner,
                  bsdf_type=str(report.bsdf.get("type")))


def write_report(report: Report, out) -> Path:
    """Write ``validation.json``, the PNG plots and ``index.html`` (last) into folder ``out``.

    Every file is written atomically; returns the path of ``index.html``.
    """
    with transaction():  # all the files or none
        return _write(report, ensure_writable(out, directory=True))


def _write(report: Report, out: Path) -> Path:
    images = {"albedo": plot_albedo(report, out / "albedo.png"),
              "lobes": plot_lobes(report, out / "lobes.png"), "chi2": []}
    for check in report.checks:
        if check.name.startswith("chi2["):
            angle = check.data.get("theta_deg")
            if angle is not None:
                name = plot_chi2(check, out / f"chi2_{angle:g}.png")
                if name:
                    images["chi2"].append(name)
    write_text(out / "validation.json", json.dumps(report.as_dict(), indent=1, ensure_ascii=False) + "\n")
    return write_text(out / "index.html", render_html(report, images))
