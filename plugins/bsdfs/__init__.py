"""The empirical BSDF plugins, by Mitsuba plugin name."""

from pbrmodels.plugins.bsdfs.blinnphong import BlinnPhong
from pbrmodels.plugins.bsdfs.kt_transparent import KtTransparent
from pbrmodels.plugins.bsdfs.merl import Merl
from pbrmodels.plugins.bsdfs.phong import Phong
from pbrmodels.plugins.bsdfs.torrance_sparrow import TorranceSparrow

BSDFS = {
    "phong": Phong,
    "blinnphong": BlinnPhong,
    "torrance_sparrow": TorranceSparrow,
    "kt_transparent": KtTransparent,
    "merl": Merl,
}

__all__ = ["BSDFS", "BlinnPhong", "KtTransparent", "Merl", "Phong", "TorranceSparrow"]
