"""Rebuild the README's gallery from a report folder (default: out/).

    ./dev demo && .venv/bin/python docs/make_gallery.py out
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from pbrmodels.images.imaging import contact_sheet, read_image, write_png

ROWS = {
    "cornell_box.png": [("cornell_box/direct", "direct light only"), ("cornell_box/gi", "global illumination"),
                        ("cornell_box/ao", "ambient occlusion"), ("cornell_box/direct__vs__gi.delta_e", "ΔE2000 direct vs GI")],
    "lights.png": [("multiple_lights_1975/opengl", "OpenGL local (1975 way)"), ("multiple_lights_1975/path", "path traced")],
    "shading.png": [("lowpoly_spheres/flat", "flat"), ("lowpoly_spheres/gouraud", "Gouraud"),
                    ("lowpoly_spheres/phong", "Phong shading")],
    "whiteout.png": [("whiteout/overcast", "white-out: uniform sky"), ("whiteout/one_bounce", "one bounce"),
                     ("whiteout/ao", "ambient occlusion"), ("whiteout_lamp/lamp", "with a street lamp")],
    "glass.png": [("glass/dielectric", "dielectric"), ("glass/thin", "thindielectric"), ("glass/kt", "kt_transparent")],
    "translucency.png": [("translucency/marble", "marble (volume)"), ("translucency/skimmilk", "skim milk"),
                         ("translucency/ketchup", "ketchup"), ("translucency/marble_diffuse", "marble as diffuse"),
                         ("translucency/marble_kt", "marble as kt")],
}


def main(out: Path, gallery: Path) -> None:
    gallery.mkdir(parents=True, exist_ok=True)
    for name, tiles in ROWS.items():
        images, labels = [], []
        for stem, label in tiles:
            path = out / "scenes" / f"{stem}.png"
            if path.exists():
                images.append(read_image(path)[0])
                labels.append(label)
        if images:
            write_png(gallery / name, contact_sheet(images, labels, columns=len(images), linear=False))
    shutil.copy(out / "previews" / "contact_sheet.png", gallery / "previews.png")
    shutil.copy(out / "halftone" / "methods.png", gallery / "halftone.png")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out"), Path(__file__).parent / "gallery")
