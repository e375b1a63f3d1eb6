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
  there, else the one object of the docstring's module, or of the package, whose path ends
  with it; ``~`` shows the last component only). A target in the standard library, the
  builtins or a library of :data:`EXTERNAL`, or in a private module, is not on the site: it
  stays inline code. Any other target is reported as a warning, so that
  ``mkdocs build --strict`` fails on a reference that names nothing;
- a paragraph after the last item of a Parameters or Attributes section (numpydoc has no way
  to end a section but a new heading) into a Notes section, instead of being read as items;
- the literal-block marker ``::`` at the end of a paragraph into ``:``, a citation
  ``.. [1] text`` into a paragraph ``[1] text`` and its references ``[1]_`` into ``[1]``.

The source files are never changed. Only the standard library and griffe are used.
"""

from __future__ import annotations

import builtins
import re
import sys
from collections import defaultdict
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
CITATION = re.compile(r"^(?P<indent>\s*)\.\. \[(?P<label>[\w-]+)\]\s")
CITATION_REFERENCE = re.compile(r"\[(?P<label>[\w-]+)\]_")
PACKAGE = "bimanual"
# The libraries outside the standard library that the docstrings cite (their own sites hold
# their documentation): a reference into one stays inline code, without a warning.
EXTERNAL = {
    "dask", "distributed", "gymnasium", "matplotlib", "mujoco", "numba", "numpy", "optuna",
    "pinocchio", "pydantic", "pygame", "scipy", "skfuzzy", "stable_baselines3", "torch",
    "trimesh",
}  # fmt: skip


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx markup of every docstring of the package once it is loaded."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: object) -> None:
        """Rewrite the docstrings of ``pkg`` and of every object under it."""
        if pkg.path != PACKAGE:
            return
        objects = list(_walk(pkg))
        by_name: dict[str, list[str]] = defaultdict(list)
        for obj in objects:
            by_name[obj.name].append(obj.path)
        for obj in objects:
            if obj.docstring is not None:
                obj.docstring.value = rewrite(obj.docstring.value, obj, pkg, by_name)


def _walk(obj: griffe.Object) -> Iterator[griffe.Object]:
    """``obj`` and every object defined under it (imported names are their source's)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias and isinstance(member, griffe.Object):
            yield from _walk(member)


def rewrite(
    text: str, obj: griffe.Object, pkg: griffe.Module, by_name: dict[str, list[str]]
) -> str:
    """One docstring's text with its Sphinx markup in Markdown (see the module's docstring);
    ``by_name`` lists the paths of the package's objects by their last name."""
    lines = _end_item_sections(_math_blocks(text.splitlines()))
    text = "\n".join(_citations(_literal_markers(lines)))
    text = CITATION_REFERENCE.sub(lambda m: f"&#91;{m['label']}&#93;", text)
    text = MATH_ROLE.sub(lambda m: f"\\({m['tex'].strip()}\\)", text)
    return XREF_ROLE.sub(lambda m: _reference(m["body"], obj, pkg, by_name), text)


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


def _citations(lines: list[str]) -> list[str]:
    """``.. [1] text`` as a paragraph of its own, ``[1] text`` (the brackets as HTML entities:
    neither a Markdown link nor arithmatex's ``\\[``)."""
    out: list[str] = []
    for line in lines:
        m = CITATION.match(line)
        if m:
            if out and out[-1].strip():
                out.append("")
            line = f"{m['indent']}&#91;{m['label']}&#93; {line[m.end() :]}"
        out.append(line)
    return out


def _reference(
    body: str, obj: griffe.Object, pkg: griffe.Module, by_name: dict[str, list[str]]
) -> str:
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
    found = _resolve(target, obj, pkg) or _by_suffix(target, obj, pkg, by_name)
    if found is None:
        head = target.lstrip(".").split(".", 1)[0]
        if (
            head not in EXTERNAL
            and head not in sys.stdlib_module_names
            and not hasattr(builtins, head)
        ):
            _log.warning(
                "%s: cross-reference to %s, which names nothing in the package (a library's "
                "name belongs in EXTERNAL of scripts/griffe_sphinx_roles.py)",
                obj.path,
                target,
            )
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


def _by_suffix(
    target: str, obj: griffe.Object, pkg: griffe.Module, by_name: dict[str, list[str]]
) -> str | None:
    """The one object whose path ends with ``target``, in the docstring's module first, then
    in the package (Sphinx's search for a name it cannot resolve in scope), or None."""
    name = target.lstrip(".")
    paths = [p for p in by_name.get(name.rsplit(".", 1)[-1], []) if p.endswith(f".{name}")]
    module = obj.module.path
    for group in ([p for p in paths if p.startswith(f"{module}.")], paths):
        if len(group) == 1:
            return _lookup(group[0], pkg)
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
