"""What a model definition is made of: :class:`Model`, :class:`Parameter`,
:class:`Fresnel`, :class:`Switch` and the direction type :class:`Vec`.

A model is written once, as a subclass of :class:`Model`, and the toolkit
makes everything else from it (:mod:`pbrmodels.models`): its Mitsuba
plugin, its JAX formula, its fit and its explorer sliders. This module
imports neither JAX nor Mitsuba: a definition can be read by every part of
the toolkit, and by a plugin registration that needs Dr.Jit alone.

Example, in a file of the user's own::

    import pbrmodels

    class WardIsotropic(pbrmodels.Model):
        \"\"\"Isotropic Ward (1992).\"\"\"
        name = "ward_iso"
        parameters = {
            "kd": pbrmodels.Parameter(0.2, 0.0, 1.0, color=True),
            "ks": pbrmodels.Parameter(0.1, 0.0, 1.0, color=True),
            "alpha": pbrmodels.Parameter(0.2, 1e-3, 1.0),
        }
        sampling = ("beckmann", "alpha")

        def eval(self, xp, p, wi, wo):
            hx, hy, hz = wi.x + wo.x, wi.y + wo.y, wi.z + wo.z
            a2 = p["alpha"] * p["alpha"]
            lobe = xp.exp(-(hx * hx + hy * hy) / (hz * hz * a2)) / (4 * xp.pi * a2 * xp.sqrt(wi.z * wo.z))
            return p["kd"] / xp.pi + p["ks"] * lobe
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: The lobes a plugin can importance sample, and the kind of parameter that sets their width:
#: ``cosine`` (none), ``phong`` (an exponent, about the mirror direction of wi),
#: ``blinnphong`` (an exponent, of half vectors; two exponents n_u, n_v for Ashikhmin and
#: Shirley's (2000) anisotropic distribution of half vectors), ``beckmann`` / ``ggx`` (a roughness
#: α, of half vectors; two parameters for an anisotropic α_u, α_v in the plugin's tangent frame).
SAMPLING_LOBES = ("cosine", "phong", "blinnphong", "beckmann", "ggx")
#: The lobes by what they are (the names above are the words a definition writes).
LOBE_COSINE, LOBE_MIRROR_POWER, LOBE_HALF_POWER, LOBE_BECKMANN, LOBE_GGX = SAMPLING_LOBES
#: The lobes of half vectors distributed as a microfacet normal distribution (roughness parameters).
MICROFACET_LOBES = (LOBE_BECKMANN, LOBE_GGX)
#: The power-cosine lobes (exponent parameters).
POWER_LOBES = (LOBE_MIRROR_POWER, LOBE_HALF_POWER)


class ModelError(ValueError):
    """A model definition that the toolkit cannot use (the message says what and where)."""


@dataclass(frozen=True)
class Parameter:
    """One numeric parameter of a model.

    Parameters
    ----------
    default : float
        The value a plugin takes when the parameter is not given (a float
        also for a colour parameter: it is grey).
    low, high : float
        The allowed range, closed: the plugin refuses values outside it,
        fits search inside it and explorer sliders span it.
    color : bool
        An RGB parameter (a texture in the plugin, one value per channel in
        a fit); otherwise a scalar.
    doc : str
        One line for the docs and the explorer.
    fit : (float, float), optional
        The range a fit searches, where it is narrower than [low, high]
        (e.g. a Phong exponent that may be 0 but is fitted from 0.5). A fit
        searches it in log scale when its ends are positive and a hundred
        or more apart.
    slider : (float, float), optional
        The explorer slider's initial span, where [low, high] is too wide to
        move through (it grows when a fit lands beyond it).
    optional : bool
        A parameter that fits hold at its default unless asked to fit the
        optional ones (``fit(..., optional=True)``): Lafortune's second
        lobe, which is off (zero) at its defaults. The plugin, the formula
        and the explorer treat it as any other.
    """

    default: float
    low: float
    high: float
    color: bool = False
    doc: str = ""
    fit: tuple | None = None
    slider: tuple | None = None
    optional: bool = False

    @property
    def fit_range(self) -> tuple[float, float]:
        return tuple(float(v) for v in (self.fit or (self.low, self.high)))

    @property
    def log_scale(self) -> bool:
        """Whether fits and grids treat the parameter in log scale."""
        lo, hi = self.fit_range
        return lo > 0 and math.isfinite(hi) and hi / lo >= 100.0

    @property
    def slider_range(self) -> tuple[float, float]:
        return tuple(float(v) for v in (self.slider or (self.low, self.high)))

    def describe_range(self) -> str:
        hi = "∞" if math.isinf(self.high) else f"{self.high:g}"
        return f"[{self.low:g}, {hi}]"


@dataclass(frozen=True)
class Switch:
    """A boolean option of a model (``correction``, say): not fitted, not a
    slider's number; the formula reads ``p[name]`` as a Python bool and may
    branch on it with ``if``."""

    default: bool = False
    doc: str = ""


@dataclass(frozen=True)
class Fresnel:
    """The Fresnel term of a model, given to the plugin as Torrance–Sparrow's
    are: ``eta`` (a dielectric, a number or one of Mitsuba's IOR names),
    ``eta`` and ``k`` (a conductor), ``material`` (one of Mitsuba's conductor
    presets, as ``roughconductor``) or ``F0`` (Schlick). The formula calls
    it: ``F = p["fresnel"](cos_theta)`` gives the reflectance of the current
    channel. A fit borrows the reference's own term, or fits Schlick's
    ``F0`` or a dielectric ``eta`` (``--fit-fresnel``).

    Parameters
    ----------
    default_eta : float
        The dielectric index used when no Fresnel property is given.
    weight : str, optional
        The parameter that scales the Fresnel lobe (``ks``): when a fit
        fits Schlick's F0, F0 is the specular colour and this parameter
        stays 1, as the two are nearly degenerate (ks·F0 at normal
        incidence, ks at grazing).
    """

    default_eta: float = 1.5
    weight: str | None = None
    doc: str = "Fresnel reflectance: eta, eta + k, material or F0"

    def fitted(self) -> dict:
        """The parameters a fit (or a slider) may give the term instead of
        the reference's own: Schlick's ``F0`` (RGB) or a dielectric ``eta``."""
        return {"F0": Parameter(0.9, 0.0, 1.0, color=True, doc="Schlick's reflectance at normal incidence"),
                "eta": Parameter(1.5, 1.0, 10.0, doc="index of refraction of a dielectric", fit=(1.0, 4.0),
                                 slider=(1.0, 3.0))}


@dataclass(frozen=True)
class Vec:
    """A direction (x, y, z) in the local shading frame (z the normal), as
    the formula sees it: arithmetic with vectors and numbers, and
    ``xp.dot``, ``xp.normalize``. Its components are arrays of any of the
    namespaces (``xp.vector`` makes one); in the plugin the toolkit passes
    Mitsuba's own ``Vector3f`` as ``wi`` and ``wo``, which behaves alike and
    mixes with it."""

    x: object
    y: object
    z: object

    def __add__(self, other):
        return Vec(self.x + other.x, self.y + other.y, self.z + other.z)

    __radd__ = __add__

    def __sub__(self, other):
        return Vec(self.x - other.x, self.y - other.y, self.z - other.z)

    def __rsub__(self, other):
        return Vec(other.x - self.x, other.y - self.y, other.z - self.z)

    def __neg__(self):
        return Vec(-self.x, -self.y, -self.z)

    def __mul__(self, s):
        return Vec(self.x * s, self.y * s, self.z * s)

    __rmul__ = __mul__

    def __truediv__(self, s):
        return Vec(self.x / s, self.y / s, self.z / s)

    def __iter__(self):
        return iter((self.x, self.y, self.z))


class Model:
    """The base class of a model definition: subclass it, and give

    ``name``
        the Mitsuba plugin name (an identifier that no Mitsuba or pbrmodels
        plugin has);
    ``parameters``
        name → :class:`Parameter` (or :class:`Switch`, :class:`Fresnel`), in
        the order of the docs and the sliders;
    ``sampling``
        ``(lobe, parameter)``: the lobe the plugin importance samples, one of
        :data:`SAMPLING_LOBES`, and the parameter that sets its width (a
        pair of names for anisotropic ``beckmann``/``ggx``); the default is
        ``("cosine", None)``;
    ``eval(self, xp, p, wi, wo)``
        the BRDF value f (without cos θo) for one direction pair and one
        colour channel: ``wi`` the viewer, ``wo`` the light, unit vectors
        with ``.x``, ``.y``, ``.z`` in the local frame, both above the
        surface (zero below the horizon is the toolkit's job); ``p`` the
        parameters by name; ``xp`` the array namespace (``exp``, ``sqrt``,
        ``where``, ``pi``, ``dot``, ``normalize``, ...: the same names in
        JAX, Dr.Jit and NumPy, :mod:`pbrmodels.models.xp`). Write it with
        ``xp.where`` rather than ``if`` on values.

    Optional:

    ``label``
        the name people read (the explorer's menu); default: the first line
        of the docstring;
    ``diffuse``, ``specular``
        the parameters that are the diffuse reflectance (Mitsuba's
        ``eval_diffuse_reflectance``, the ``aov`` albedo) and the specular
        weight; they set how often the plugin samples the cosine lobe and
        the declared lobe (half and half when they are not given), and
        ``conserve_energy`` bounds their sum;
    ``reciprocal``
        False for a model that is not: ``validate`` then skips reciprocity,
        and the plugin evaluates the adjoint f(wo, wi) under a light tracer
        (``TransportMode.Importance``), which walks from the light;
    ``preview``
        parameters for the material previews of the report;
    ``correspondence``
        ``(parameter, function of Beckmann α, label)``: the value the
        literature expects a fit to a Beckmann ``roughconductor`` to find
        (Walter et al. 2007 for Blinn-Phong's n), drawn beside the fitted
        values and reported as their ratio;
    ``plugin``
        a hand-written Dr.Jit plugin class for speed (``"module:Class"``),
        registered under ``name`` instead of the generated one and tested
        equal to it; or the type of an existing plugin that the model's
        dictionaries load as (see :meth:`bsdf`);
    ``fit_solver``
        the lobe the normal-equations solver of ``pbrmodels.fits.solve``
        knows this model as (built-ins only); other models are fitted by
        optimistix;
    ``aliases``
        name → the parameters it sets, as Mitsuba's ``alpha`` sets
        ``alpha_u`` and ``alpha_v``: ``{"alpha": ("alpha_u", "alpha_v")}``.
        The plugin takes either the alias or its parameters (not both), and
        so do :func:`pbrmodels.reference.brdf` and the dictionaries a model
        loads from. A fit moves an alias as *one* unknown, its parameters
        tied to it: every reference and sample set the fits take is
        isotropic (the sample sets hold φi = 0), so an anisotropic model is
        fitted in its isotropic form, and its result lists each parameter
        (equal) so that it loads back as it was fitted.
    """

    name: str = ""
    parameters: dict = {}
    sampling: tuple = ("cosine", None)
    label: str | None = None
    diffuse: str | None = None
    specular: str | None = None
    reciprocal: bool = True
    preview: dict | None = None
    correspondence: tuple | None = None
    plugin: str | None = None
    fit_solver: str | None = None
    aliases: dict = {}
    #: where a built-in sorts among the others (tables, menus); user models follow in registration order
    order: float = 1000.0

    def eval(self, xp, p, wi, wo):  # pragma: no cover - the subclass's formula
        raise NotImplementedError

    def fit_start(self, scalars: dict) -> dict:
        """Where a fit starts the colour parameters it moves (those the
        formula is not affine in) at a point of its grid over the scalar
        ones, ``scalars`` (name → float): {} for their defaults. A model
        whose colours set a lobe's magnitude together with a scalar
        (Lafortune's :math:`|C|^n`) starts them where the lobe reflects about what a
        surface can, so that each grid point is a fair start."""
        return {}

    # ---------------------------------------------------------------- derived facts

    @classmethod
    def title(cls) -> str:
        """The name people read: ``label``, or the docstring's first line."""
        if cls.label:
            return cls.label
        doc = (cls.__doc__ or "").strip().splitlines()
        return doc[0].rstrip(".") if doc and doc[0] else cls.name

    @classmethod
    def numeric(cls) -> dict:
        """The :class:`Parameter` entries (what fits move and sliders show)."""
        return {k: v for k, v in cls.parameters.items() if isinstance(v, Parameter)}

    @classmethod
    def switches(cls) -> dict:
        return {k: v for k, v in cls.parameters.items() if isinstance(v, Switch)}

    @classmethod
    def fitted(cls, optional: bool = False) -> dict:
        """The :class:`Parameter` entries a fit moves: all of them with
        ``optional``, else all but the :attr:`~Parameter.optional` ones."""
        return {k: p for k, p in cls.numeric().items() if optional or not p.optional}

    @classmethod
    def alias_of(cls, name: str) -> str | None:
        """The alias that sets parameter ``name``, or None."""
        return next((alias for alias, targets in cls.aliases.items() if name in targets), None)

    @classmethod
    def expand_aliases(cls, properties: dict) -> dict:
        """``properties`` with every alias replaced by the parameters it sets
        (``{"alpha": 0.2}`` → ``{"alpha_u": 0.2, "alpha_v": 0.2}``).

        Raises
        ------
        UserError
            An alias given together with one of its parameters.
        """
        from pbrmodels.base.errors import UserError

        out = dict(properties)
        for alias, targets in cls.aliases.items():
            if alias not in out:
                continue
            both = [t for t in targets if t in out]
            if both:
                raise UserError(f"{cls.name}: give either {alias!r} or {', '.join(map(repr, targets))}, "
                                 f"not both ({alias!r} and {both[0]!r} given)")
            value = out.pop(alias)
            out.update(dict.fromkeys(targets, value))
        return out

    @classmethod
    def fresnel(cls) -> tuple[str, Fresnel] | None:
        """(key, :class:`Fresnel`) of the model's Fresnel term, or None."""
        found = [(k, v) for k, v in cls.parameters.items() if isinstance(v, Fresnel)]
        return found[0] if found else None

    @classmethod
    def diffuse_parameter(cls) -> str | None:
        """The diffuse reflectance's parameter: ``diffuse``, or ``kd`` if the model has one."""
        if cls.diffuse is not None:
            return cls.diffuse
        return "kd" if "kd" in cls.numeric() else None

    @classmethod
    def specular_parameter(cls) -> str | None:
        if cls.specular is not None:
            return cls.specular
        return "ks" if "ks" in cls.numeric() else None

    @classmethod
    def defaults(cls) -> dict:
        """Every parameter at its default (Fresnel terms left out)."""
        return {k: v.default for k, v in cls.parameters.items() if not isinstance(v, Fresnel)}

    def bsdf(self, params: dict) -> dict:
        """The ``mi.load_dict`` dictionary of the model at ``params`` (plugin
        properties by name): ``{"type": name, **params}``. A model whose
        dictionaries load as another plugin (``plugin`` names a type)
        overrides this to say how."""
        return {"type": self.name, **params}

    def bsdf_type(self) -> str:
        """The plugin type the model's dictionaries load as: its own ``name``,
        or the existing plugin ``plugin`` names (``"diffuse"``)."""
        return self.plugin if self.plugin and ":" not in self.plugin else self.name

    def claims(self, bsdf: dict) -> bool:
        """Whether a dictionary of type :meth:`bsdf_type` is this model (where
        two models share a plugin, as Phong and Phong 1975 do, each says
        which dictionaries are its own)."""
        return True

    def properties(self, bsdf: dict) -> dict:
        """The model's parameters in a ``load_dict`` dictionary of it (the
        inverse of :meth:`bsdf`): ``bsdf`` without its ``type`` (and ``id``)."""
        return {k: v for k, v in bsdf.items() if k not in ("type", "id")}
