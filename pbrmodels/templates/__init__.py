"""The HTML pages' Jinja2 templates (package data) and the environment that renders them.

The report (``report.html.j2``, :func:`pbrmodels.report.page`) and the
validation page (``validation.html.j2``,
:func:`pbrmodels.validation.html.render_html`) are templates with
autoescaping on: every value is escaped where the template writes it, so
the Python code passes data and never markup, and no value needs escaping
by hand.
"""

from __future__ import annotations

import functools
import json


@functools.cache
def environment():
    """The shared :class:`jinja2.Environment`: templates of this package, autoescaped, strict
    about undefined names; filters ``json`` (``json.dumps``, any value) and ``percent`` (0.203 → 20.3%)."""
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("pbrmodels", "templates"), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters["json"] = lambda value: json.dumps(value, default=str)
    env.filters["percent"] = lambda value: f"{value:.1%}"
    return env


def render(name: str, **context) -> str:
    """The template ``name`` (e.g. ``"report.html.j2"``) rendered with ``context``."""
    return environment().get_template(name).render(**context)
