"""The explorer's models: their parameters (the sliders) and their BRDF,
evaluated with the reference formulas of :mod:`pbrmodels.reference`.

Nothing here is a formula of its own: :func:`model_brdf` calls
:meth:`pbrmodels.fits.models.FitModel.brdf` (the very function the fits
minimise) for Lambert, Phong, Blinn-Phong and Torrance–Sparrow, and
:func:`pbrmodels.reference.phong_1975` for Phong's 1975 variant, jitted once
per model and Fresnel mode. :func:`model_bsdf` is the ``load_dict``
dictionary of the same material, for the preview and the Copy button.

The Torrance–Sparrow Fresnel term is one of

``reference``
    the reference's own term (conductor η + ik or dielectric η, as
    :func:`pbrmodels.fits.reference.reference_fresnel` finds it: what
    ``pbrmodels fit`` uses unless told otherwise);
``F0``
    Schlick's approximation with an RGB normal-incidence reflectance;
``eta``
    a dielectric of index η.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

#: The models the explorer offers: name → label. ``phong_1975`` is the
#: ``phong`` plugin with ``eta`` (Phong's Fresnel weight W(i) in place of ks).
MODELS = {
    "lambert": "Lambert",
    "phong": "Phong",
    "phong_1975": "Phong 1975",
    "blinnphong": "Blinn-Phong",
    "torrance_sparrow": "Torrance-Sparrow",
}
#: Models the fitting pipeline fits (``pbrmodels fit MODEL``).
FITTABLE = ("lambert", "phong", "blinnphong", "torrance_sparrow")
#: Torrance–Sparrow Fresnel modes (module docstring).
FRESNEL_MODES = ("reference", "F0", "eta")
CHANNELS = ("R", "G", "B")


@dataclass(frozen=True)
class Parameter:
    """One slider: ``name`` (the plugin parameter; RGB parameters have one
    slider per channel, ``kd.R`` …), its range, step and start value."""

    name: str
    start: float
    end: float
    step: float
    value: float
    rgb: bool = False
    #: the largest value accepted (a fit may land beyond the slider's end, which then grows)
    maximum: float | None = None

    @property
    def upper(self) -> float:
        return self.end if self.maximum is None else self.maximum


_KD = Parameter("kd", 0.0, 1.0, 0.001, 0.1, rgb=True)
_KS = Parameter("ks", 0.0, 1.0, 0.001, 0.6, rgb=True)
_N = Parameter("n", 0.0, 2000.0, 0.1, 60.0, maximum=1e5)
_M = Parameter("m", 0.005, 1.0, 0.0005, 0.2)
_F0 = Parameter("F0", 0.0, 1.0, 0.001, 0.9, rgb=True)
_ETA = Parameter("eta", 1.0, 3.0, 0.001, 1.5)

#: The parameters of each model (and Fresnel mode), in slider order.
PARAMETERS = {
    "lambert": (Parameter("kd", 0.0, 1.0, 0.001, 0.5, rgb=True),),
    "phong": (_KD, _KS, _N),
    "phong_1975": (_KD, _N, _ETA),
    "blinnphong": (_KD, _KS, Parameter("n", 0.0, 2000.0, 0.1, 200.0, maximum=1e5)),
    "torrance_sparrow": (_KD, _KS, _M),
}
#: The Torrance–Sparrow Fresnel parameters per mode.
FRESNEL_PARAMETERS = {"reference": (), "F0": (_F0,), "eta": (_ETA,)}


def parameters(model: str, fresnel: str = "reference") -> tuple[Parameter, ...]:
    """The sliders of ``model`` (with Torrance–Sparrow's Fresnel ``fresnel``)."""
    check_model(model)
    extra = FRESNEL_PARAMETERS[check_fresnel(fresnel)] if model == "torrance_sparrow" else ()
    return PARAMETERS[model] + extra


def slider_names(model: str, fresnel: str = "reference") -> list[str]:
    """One name per slider: ``kd.R``, ``kd.G``, ``kd.B``, ``n``, …"""
    return [f"{p.name}.{c}" if p.rgb else p.name for p in parameters(model, fresnel)
            for c in (CHANNELS if p.rgb else ("",))]


def default_values(model: str, fresnel: str = "reference") -> dict[str, float]:
    """Slider name → start value."""
    return {name: _parameter(model, fresnel, name).value for name in slider_names(model, fresnel)}


def _parameter(model: str, fresnel: str, slider: str) -> Parameter:
    base = slider.split(".")[0]
    return next(p for p in parameters(model, fresnel) if p.name == base)


def check_model(model: str) -> str:
    from pbrmodels.base.errors import UserError

    if model not in MODELS:
        raise UserError(f"unknown model {model!r}; choose from {', '.join(MODELS)}")
    return model


def check_fresnel(fresnel: str) -> str:
    from pbrmodels.base.errors import UserError

    if fresnel not in FRESNEL_MODES:
        raise UserError(f"unknown Fresnel mode {fresnel!r}; choose from {', '.join(FRESNEL_MODES)}")
    return fresnel


def check_values(model: str, fresnel: str, values: dict[str, float]) -> dict[str, float]:
    """``values`` (slider name → number) with every slider of the model,
    each finite and within its slider's range; a one-line
    :class:`~pbrmodels.base.errors.UserError` otherwise."""
    import math

    from pbrmodels.base.errors import UserError

    out = {}
    for name in slider_names(model, fresnel):
        p = _parameter(model, fresnel, name)
        value = values.get(name, p.value)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UserError(f"{name} must be a finite number, got {value!r}")
        if not p.start <= value <= p.upper:
            raise UserError(f"{name} must be in [{p.start:g}, {p.upper:g}], got {value:g}")
        out[name] = float(value)
    return out


def grouped(model: str, fresnel: str, values: dict[str, float]) -> dict:
    """Slider values → plugin parameters: RGB ones as 3-lists, the others as floats."""
    out = {}
    for p in parameters(model, fresnel):
        out[p.name] = [values[f"{p.name}.{c}"] for c in CHANNELS] if p.rgb else values[p.name]
    return out


def energy_warnings(model: str, fresnel: str, values: dict[str, float]) -> list[str]:
    """What a user should know about the values (not errors): kd + ks > 1
    in a channel (the model reflects more light than it receives)."""
    p = grouped(model, fresnel, values)
    if "ks" not in p:
        return []
    over = [c for c, kd, ks in zip(CHANNELS, p["kd"], p["ks"]) if kd + ks > 1.0 + 1e-9]
    return [f"kd + ks > 1 in {', '.join(over)}: the model can reflect more light than it receives"] if over else []


# ----------------------------------------------------------------- the BRDF

def _fit_fresnel_mode(fresnel: str, reference_fresnel) -> str:
    """The :class:`~pbrmodels.fits.models.FitModel` Fresnel mode of a
    Torrance–Sparrow model: the reference's kind (``conductor`` /
    ``dielectric``), or ``F0`` when it has none, or the slider's own."""
    if fresnel != "reference":
        return fresnel
    kind = getattr(reference_fresnel, "kind", "none")
    return kind if kind in ("conductor", "dielectric") else "F0"


@functools.lru_cache(maxsize=None)
def _compiled(model: str, mode: str | None):
    """A jitted f(params, wi, wo) → (N, 3) for one model and Fresnel mode."""
    import jax

    from pbrmodels import reference

    if model == "phong_1975":
        def f(p, data, wi, wo):
            return reference.phong_1975(wi, wo, p["kd"], p["n"], p["eta"])
    else:
        from pbrmodels.fits.models import FitModel

        fit_model = FitModel(model, mode)

        def f(p, data, wi, wo):
            return fit_model.brdf(p, wi, wo, data)
    return jax.jit(f)


def model_brdf(model: str, fresnel: str, values: dict[str, float], wi: np.ndarray, wo: np.ndarray,
               reference_fresnel=None) -> np.ndarray:
    """f(wi, wo) of the model at the slider ``values``, (N, 3) float64.

    ``reference_fresnel`` is the reference's
    :class:`~pbrmodels.fits.reference.Fresnel` (used by Torrance–Sparrow in
    the ``reference`` Fresnel mode; Schlick with the F0 slider's start value
    when the reference has none).
    """
    import jax.numpy as jnp

    p = grouped(model, fresnel, check_values(model, fresnel, values))
    mode = _fit_fresnel_mode(fresnel, reference_fresnel) if model == "torrance_sparrow" else None
    data = {}
    if mode == "conductor":
        data = {"eta": jnp.asarray(reference_fresnel.eta, jnp.float32), "k": jnp.asarray(reference_fresnel.k, jnp.float32)}
    elif mode == "dielectric":
        data = {"eta": jnp.asarray(reference_fresnel.eta, jnp.float32)}
    if mode == "F0" and "F0" not in p:
        p["F0"] = [_F0.value] * 3
    arrays = {k: jnp.asarray(v, jnp.float32) for k, v in p.items()}
    f = _compiled(model, mode)(arrays, data, jnp.asarray(wi, jnp.float32), jnp.asarray(wo, jnp.float32))
    return np.asarray(f, dtype=np.float64).reshape(len(wi), -1) * np.ones((1, 3))


def model_bsdf(model: str, fresnel: str, values: dict[str, float], reference_fresnel=None) -> dict:
    """The ``load_dict`` dictionary of the model at ``values`` (what the
    preview renders and Copy gives): the pbrmodels plugin of that name
    (``phong`` with ``eta`` for Phong 1975; Mitsuba's ``diffuse`` for
    Lambert, as :meth:`~pbrmodels.fits.models.FitModel.bsdf_dict`)."""
    from pbrmodels.fits.models import FitModel

    p = grouped(model, fresnel, check_values(model, fresnel, values))
    if model == "phong_1975":
        return {"type": "phong", **p}
    if model == "torrance_sparrow":
        mode = _fit_fresnel_mode(fresnel, reference_fresnel)
        if mode in ("conductor", "dielectric"):
            p.update(reference_fresnel.plugin or {})
        elif mode == "F0" and "F0" not in p:
            p["F0"] = [_F0.value] * 3
        return FitModel(model, mode).bsdf_dict(p)
    return FitModel(model).bsdf_dict(p)


def values_from_fit(result: dict) -> tuple[str, dict[str, float]]:
    """(Fresnel mode, slider values) of a :func:`pbrmodels.fit` result."""
    params = result["params"]
    mode = result.get("fresnel_mode")
    fresnel = {"F0": "F0", "eta": "eta"}.get(mode, "reference")
    values = {}
    for name in slider_names(result["model"], fresnel):
        base, _, channel = name.partition(".")
        value = params[base]
        values[name] = float(value[CHANNELS.index(channel)] if channel else value)
    return fresnel, values
