"""A griffe extension for the documentation site: the docstrings' Sphinx markup in Markdown.

The package's docstrings are numpydoc with Sphinx roles (``:func:`x```, ``:math:`x```) and
``.. math::`` blocks, as Sphinx reads them. mkdocstrings renders docstrings as Markdown, where
these would show as literal text, so before rendering this extension rewrites, in every
docstring of the package (mkdocs.yml loads it into mkdocstrings' Python handler):

- ``:math:`x``` into ``\\(x\\)`` and a ``.. math::`` block into a ``\\[ ... \\]`` block, which
  pymdownx.arithmatex hands to MathJax;
- ``:func:``, ``:class:``, ``:mod:``, ``:meth:``, ``:attr:``, ``:data:``, ``:obj:``, ``:exc:``
  and ``:const:`` into a link to the object's page, resolved as Sphinx does (an absolute dotted
  path, a name relative to the docstring's own module, class or package, or a name imported
  there; ``~`` shows the last component only). A target outside the package (``format``,
  ``numpy.ndarray``) or in a private module is not rendered on the site: it stays inline code.
  A target inside the package that does not exist is reported as a warning, so that
  ``mkdocs build --strict`` fails on it;
- a paragraph after the last item of a Parameters or Attributes section (numpydoc has no way
  to end a section but a new heading) into a Notes section, instead of being read as items;
- the literal-block marker ``::`` at the end of a paragraph into ``:``.

The source files are never changed. Only the standard library and griffe are used.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from html import escape

import griffe

# griffe's logger: mkdocstrings passes its records to MkDocs, whose --strict counts warnings.
_log = griffe.logger

MATH_ROLE = re.compile(r":math:`(?P<tex>[^`]*)`")
XREF_ROLE = re.compile(
    r":(?:py:)?(?:func|class|mod|meth|attr|data|obj|exc|const):`(?P<body>[^`]+)`"
)
EXPLICIT_TITLE = re.compile(r"(?P<title>.*?)\s*<(?P<target>[^<>]+)>$", re.DOTALL)
MATH_DIRECTIVE = re.compile(r"^(?P<indent>\s*)\.\. math::\s*(?P<first>.*)$")
SECTION_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")
ITEM_SECTIONS = {"parameters", "other parameters", "attributes"}
ITEM = re.compile(r"^\s*\*{0,2}[\w.]+(?:\s*,\s*\*{0,2}[\w.]+)*\s*(?::.*)?$")
LITERAL_MARKER = re.compile(r"(?<=\S)(?P<space>\s?)::$")
PACKAGE = "bimanual"


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx markup of every docstring of the package once it is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: object) -> None:
        """Rewrite the docstrings of ``pkg`` and of every object under it."""
        if pkg.path != PACKAGE:
            return
        for obj in _walk(pkg):
            if obj.docstring is not None:
                obj.docstring.value = rewrite(obj.docstring.value, obj, pkg)


def _walk(obj: griffe.Object) -> Iterator[griffe.Object]:
    """``obj`` and every object defined under it (imported names are their source's)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias and isinstance(member, griffe.Object):
            yield from _walk(member)


def rewrite(text: str, obj: griffe.Object, pkg: griffe.Module) -> str:
    """One docstring's text with its Sphinx markup in Markdown (see the module's docstring)."""
    lines = _end_item_sections(_math_blocks(text.splitlines()))
    text = "\n".join(_literal_markers(lines))
    text = MATH_ROLE.sub(lambda m: f"\\({m['tex'].strip()}\\)", text)
    return XREF_ROLE.sub(lambda m: _reference(m["body"], obj, pkg), text)


def _math_blocks(lines: list[str]) -> list[str]:
    r"""``.. math:: x`` (and its indented continuation or body) as ``\[ x \]`` blocks; a blank
    line in the body separates two equations, as in Sphinx."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        m = MATH_DIRECTIVE.match(lines[i])
        if not m:
            out.append(lines[i])
            i += 1
            continue
        indent = m["indent"]
        body = [m["first"]] if m["first"].strip() else []
        i += 1
        while i < len(lines) and (
            not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > len(indent)
        ):
            body.append(lines[i].strip())
            i += 1
        while body and not body[-1]:  # the blank lines after the block stay outside it
            body.pop()
            i -= 1
        equations = "\n".join(body).strip().split("\n\n")
        for tex in equations:
            out += ["", f"{indent}\\[", *(f"{indent}{t}" for t in tex.splitlines()), f"{indent}\\]"]
        out.append("")
    return out


def _end_item_sections(lines: list[str]) -> list[str]:
    """A line at the items' indentation of a Parameters or Attributes section that is no item
    (``name``, ``name : type``, ``a, b : type``) starts a Notes section."""
    out: list[str] = []
    section: str | None = None
    base: int | None = None
    for i, line in enumerate(lines):
        heading = i + 1 < len(lines) and SECTION_UNDERLINE.match(lines[i + 1]) and line.strip()
        if heading:
            section, base = line.strip().lower(), None
        elif section in ITEM_SECTIONS and line.strip() and not SECTION_UNDERLINE.match(line):
            indent = len(line) - len(line.lstrip())
            base = indent if base is None else base
            if indent == base and not ITEM.match(line):
                pad = " " * indent
                out += [f"{pad}Notes", f"{pad}-----"]
                section = "notes"
        out.append(line)
    return out


def _literal_markers(lines: list[str]) -> list[str]:
    """Sphinx's ``text::`` before a literal block reads ``text:``; ``text ::`` reads ``text``."""
    out = []
    for i, line in enumerate(lines):
        blank_next = i + 1 < len(lines) and not lines[i + 1].strip()
        if blank_next and not line.lstrip().startswith(".. "):
            line = LITERAL_MARKER.sub(lambda m: "" if m["space"] else ":", line)
        out.append(line)
    return out


def _reference(body: str, obj: griffe.Object, pkg: griffe.Module) -> str:
    """One cross-reference role's body as a link to its target's page, or inline code."""
    explicit = EXPLICIT_TITLE.match(body)
    # A target may be wrapped across lines of the docstring: its whitespace is dropped.
    target = re.sub(r"\s+", "", explicit["target"] if explicit else body)
    no_link = target.startswith("!")
    short = target.lstrip("!").startswith("~")
    target = target.lstrip("!~")
    if explicit:
        title = " ".join(explicit["title"].split())
    else:
        title = target.lstrip(".").rsplit(".", 1)[-1] if short else target.lstrip(".")
    code = f"<code>{escape(title)}</code>"
    if no_link:
        return code
    found = _resolve(target, obj, pkg)
    if found is None:
        if target.startswith(f"{PACKAGE}."):
            _log.warning("%s: cross-reference to %s, which does not exist", obj.path, target)
        return code
    if any(part.startswith("_") and not part.startswith("__") for part in found.split(".")):
        return code  # a private module's or name's object: not on the site
    return f'<autoref identifier="{escape(found)}">{code}</autoref>'


def _resolve(target: str, obj: griffe.Object, pkg: griffe.Module) -> str | None:
    """The canonical path of ``target`` seen from ``obj``'s docstring, or None."""
    name = target.lstrip(".")
    candidates = [name] if name == PACKAGE or name.startswith(f"{PACKAGE}.") else []
    scope: griffe.Object | None = obj
    while scope is not None:
        candidates.append(f"{scope.path}.{name}")
        head = name.split(".", 1)
        try:  # a name imported into the scope, then the rest of the path under it
            resolved = scope.resolve(head[0])
        except (griffe.NameResolutionError, ValueError):
            resolved = None
        if resolved:
            candidates.append(".".join([resolved, *head[1:]]))
        scope = scope.parent
    for path in candidates:
        found = _lookup(path, pkg)
        if found is not None:
            return found
    return None


def _lookup(path: str, pkg: griffe.Module) -> str | None:
    """The canonical path of the object at ``path`` inside the package, or None."""
    if path == PACKAGE:
        return PACKAGE
    if not path.startswith(f"{PACKAGE}."):
        return None
    try:
        found = pkg[path.removeprefix(f"{PACKAGE}.")]
        return str(found.canonical_path) if found.canonical_path.startswith(PACKAGE) else None
    except (KeyError, ValueError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None
