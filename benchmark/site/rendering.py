"""The site's jinja2 environment and page renderer (shared by the build and its workers)."""

from __future__ import annotations

from typing import Any

from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from benchmark.text import safe_text

__all__ = ["Renderer", "make_environment"]


def _visible(value: Any) -> Any:
    """Every printed string with its control characters shown escaped (a NUL or an ESC in a
    model's reply is shown as \\x00, \\x1b), newlines and tabs kept; Markup (the maps, built
    from numbers) and non-strings pass unchanged. Autoescaping then applies as usual."""
    if type(value) is str:  # the common case first: one type test, one C pass
        return value if value.isprintable() else safe_text(value, multiline=True)
    if isinstance(value, str) and not isinstance(value, Markup):
        return safe_text(value, multiline=True)
    return value


_DICT_ATTRIBUTES = frozenset(dir(dict))


class _SiteEnvironment(Environment):
    """jinja2's environment with a faster `x.name` on a plain dict, which is what every
    template context here is made of. jinja2 tries `getattr(x, "name")` first and the key
    after the AttributeError; for a name that no dict has as an attribute (not `items`, `get`
    ...) that attempt always fails, so looking up the key at once gives the same value or the
    same undefined. An episode page does ~170 such lookups; they were 6x slower than this."""

    def getattr(self, obj: Any, attribute: str) -> Any:
        if type(obj) is dict and attribute not in _DICT_ATTRIBUTES:
            try:
                return obj[attribute]
            except KeyError:
                return self.undefined(obj=obj, name=attribute)
        return super().getattr(obj, attribute)


def make_environment() -> Environment:
    """The site's jinja2 environment: autoescape on for every template, undefined is an error,
    control characters escaped in every printed string. Templates are not re-read while it
    lives (`auto_reload=False`): a build is one pass over fixed templates."""
    from benchmark.geometry.decimal_text import decimal_text

    env = _SiteEnvironment(loader=PackageLoader("benchmark.site", "templates"), autoescape=True,
                           undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                           keep_trailing_newline=True, finalize=_visible, auto_reload=False)
    env.filters["decimal"] = decimal_text  # an exact number as the prompts print it
    return env


class Renderer:
    """A page's text from its template (each template looked up once) and its context."""

    def __init__(self, env: Environment | None = None):
        self.env = env or make_environment()
        self._templates: dict[str, Any] = {}

    def __call__(self, rel: str, template: str, **context: Any) -> str:
        """Render `template` for the page at `rel` (its links are relative to `root`)."""
        compiled = self._templates.get(template)
        if compiled is None:
            compiled = self._templates[template] = self.env.get_template(template)
        return str(compiled.render(root="../" * rel.count("/"), page=rel, **context))
