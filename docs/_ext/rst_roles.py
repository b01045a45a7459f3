"""A griffe extension for the API reference: the docstrings of jaxpursuit cross-reference
with Sphinx roles (``:func:`continuation```, ``:class:`~jaxpursuit.models.Model```), which
Markdown would print verbatim. Each role becomes inline code of its target (the last
component where the target starts with ``~``), before the docstring is parsed."""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const):`(~?)([^`]+)`")


def _code(m: re.Match) -> str:
    target = m.group(2).strip()
    if m.group(1):
        target = target.rsplit(".", 1)[-1]
    return f"`{target}`"


class RstRoles(griffe.Extension):
    """Replace Sphinx cross-reference roles by inline code in every docstring."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None and ":`" in obj.docstring.value:
            obj.docstring.value = _ROLE.sub(_code, obj.docstring.value)
