"""MkDocs hooks: render the Sphinx roles of the package's docstrings, and show the root CHANGELOG.md.

The docstrings are written for both Sphinx-style readers and ``help()``:
``:class:`~forcechain.solution.Solution``` and ``a``-style literals. mkdocstrings
shows them verbatim; this hook turns ``:role:`x``` into code, linked to the
object's anchor on the API page when the name is fully qualified, and drops
the doubled backticks left inside type annotations.

``changelog.md`` is a stub: the changelog lives at the repository root (where
people look for it), and its text replaces the stub when the site is built.
"""
import re
from pathlib import Path

CHANGELOG = Path(__file__).resolve().parents[1] / "CHANGELOG.md"

_ROLE = re.compile(r":(?:py:)?(?:mod|class|func|meth|attr|data|exc|obj):<code>(~?)([\w.]+)(\(\))?</code>")
_TICKS = re.compile(r"``([^`<>]+?)``")
_RAW_ROLE = re.compile(r":(?:py:)?(?:mod|class|func|meth|attr|data|exc|obj):`~?\.?([\w.]+?)(\(\))?`")


def _role(m):
    tilde, name, call = m.group(1), m.group(2), m.group(3) or ""
    shown = name.rsplit(".", 1)[-1] if tilde else name
    code = f"<code>{shown}{call}</code>"
    if name.startswith("forcechain"):
        return f'<a href="#{name}">{code}</a>'
    return code


def on_page_markdown(markdown, page, **kwargs):
    if page.file.src_uri == "changelog.md":
        return CHANGELOG.read_text(encoding="utf-8")
    return markdown


def on_page_content(html, page, **kwargs):
    html = _ROLE.sub(_role, html)
    html = _RAW_ROLE.sub(lambda m: m.group(1).rsplit(".", 1)[-1] + (m.group(2) or ""), html)  # inside code spans
    return _TICKS.sub(r"\1", html)
