"""The documentation site builds with ``mkdocs build --strict``, keeps the number markers, and
its API reference covers every public top-level package and module of ``src/bimanual``."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from file_module import load_file

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "bimanual"
API = ROOT / "docs" / "api"
# The packages the docs extra brings (pip install -c constraints.txt -e '.[docs]').
SITE_MODULES = ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")
# scripts/render_docs.py's number marker, whole: it must reach the page as it is, a comment.
VALUE = re.compile(r"<!-- value: [^\n]*? -->(?:(?!<!--)[^\n])*?<!-- /value -->")


def _missing_site_packages() -> list[str]:
    missing = []
    for name in SITE_MODULES:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ModuleNotFoundError, ValueError):
            found = False
        if not found:
            missing.append(name)
    return missing


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The site built once by ``mkdocs build --strict`` into a temporary folder."""
    if missing := _missing_site_packages():
        pytest.skip(
            f"the docs extra is not installed ({', '.join(missing)} missing): "
            "pip install -c constraints.txt -e '.[docs]'"
        )
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # Material's banner about its successor
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet"]
    build = subprocess.run(
        [*command, "--config-file", str(ROOT / "mkdocs.yml"), "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, f"mkdocs build --strict failed:\n{build.stdout}{build.stderr}"
    return out


def _page(site: Path, doc: Path) -> Path:
    """The built HTML of ``docs/NAME.md`` (MkDocs' directory URLs)."""
    return site / "index.html" if doc.stem == "index" else site / doc.stem / "index.html"


def test_every_page_is_built(site: Path) -> None:
    for doc in sorted((ROOT / "docs").glob("*.md")):
        assert _page(site, doc).is_file(), f"{doc.name}: no page in the built site"
    for doc in sorted(API.glob("*.md")):
        page = site / "api" / ("" if doc.stem == "index" else doc.stem) / "index.html"
        assert page.is_file(), f"api/{doc.name}: no page in the built site"


def test_number_markers_reach_the_pages_whole_and_hidden(site: Path) -> None:
    """Every ``<!-- value: ... -->x<!-- /value -->`` of a page is in its HTML as written (a
    comment, so invisible), none escaped into visible text."""
    seen = 0
    for doc in sorted((ROOT / "docs").glob("*.md")):
        source = doc.read_text()
        html = _page(site, doc).read_text()
        # A marker quoted in a code span is shown as code, on purpose: not a binding.
        bound = VALUE.findall(re.sub(r"`[^`\n]*`", "", source))
        for marker in bound:
            assert marker in html, f"{doc.name}: marker not kept whole in the page: {marker}"
        assert "&lt;!-- value:" not in re.sub(r"<code>.*?</code>", "", html, flags=re.DOTALL), (
            f"{doc.name}: a number marker is visible in the page"
        )
        seen += len(bound)
    assert seen > 0  # the pages do bind numbers; a site that lost them all would pass vacuously


def test_api_math_and_references_are_rendered(site: Path) -> None:
    """The docstrings' Sphinx markup became MathJax input and links, not literal text."""
    html = (site / "api" / "robot" / "index.html").read_text()
    assert 'class="arithmatex"' in html
    assert 'class="autorefs autorefs-internal"' in html
    for role in (":math:`", ":func:`", ":class:`", ":mod:`", ".. math::", ".. ["):
        assert role not in html, f"api/robot: {role} left as text"


def _roles() -> ModuleType:
    pytest.importorskip("griffe", reason="the docs extra is not installed (griffe missing)")
    return load_file(ROOT / "scripts" / "griffe_sphinx_roles.py")


def test_sphinx_markup_becomes_markdown(tmp_path: Path) -> None:
    """The griffe extension on a package of two modules, written here: math, a reference
    relative to the module, one through an import, one outside the package, a citation."""
    roles = _roles()
    import griffe

    pkg_dir = tmp_path / "bimanual"
    pkg_dir.mkdir()
    (pkg_dir / "__init__.py").write_text('"""Top."""\n')
    (pkg_dir / "b.py").write_text('def g():\n    """G."""\n')
    (pkg_dir / "a.py").write_text(
        "from bimanual.b import g\n\n\ndef f():\n"
        '    """F.\n\n    .. math:: x = 1\n\n    Uses :math:`y^2`, :func:`g`, :func:`~.f`,\n'
        '    :func:`numpy.var` and [1]_.\n\n    .. [1] A book.\n    """\n'
    )
    pkg = griffe.load("bimanual", search_paths=[tmp_path])
    f = pkg["a.f"]
    by_name = {"f": ["bimanual.a.f"], "g": ["bimanual.b.g"]}
    text = roles.rewrite(f.docstring.value, f, pkg, by_name)
    assert "\\[\nx = 1\n\\]" in text
    assert "\\(y^2\\)" in text
    assert '<autoref identifier="bimanual.b.g"><code>g</code></autoref>' in text
    assert '<autoref identifier="bimanual.a.f"><code>f</code></autoref>' in text
    assert "<code>numpy.var</code>" in text and "numpy.var</autoref>" not in text
    assert "&#91;1&#93;." in text and "&#91;1&#93; A book." in text


def _public_top_level() -> set[str]:
    """``bimanual.NAME`` for every public top-level package and module of the source."""
    names = {
        p.stem if p.is_file() else p.name
        for p in PACKAGE.iterdir()
        if (p.suffix == ".py" or (p / "__init__.py").is_file()) and not p.name.startswith("_")
    }
    return {f"bimanual.{name}" for name in names}


def test_api_reference_covers_every_public_package_and_module() -> None:
    """A new, renamed or removed top-level package is a page to add, rename or remove in
    docs/api/ and mkdocs.yml's nav (this test runs without the docs extra)."""
    documented = {
        m[1] for doc in API.glob("*.md") for m in re.finditer(r"^::: (\S+)$", doc.read_text(), re.M)
    }
    top_level = {name for name in documented if name.count(".") == 1}
    assert top_level == _public_top_level(), (
        f"docs/api/ lacks {sorted(_public_top_level() - top_level)}, "
        f"documents what is not there: {sorted(top_level - _public_top_level())}"
    )
    nav = (ROOT / "mkdocs.yml").read_text()
    for doc in API.glob("*.md"):
        assert f"api/{doc.name}" in nav, f"mkdocs.yml's nav lacks api/{doc.name}"
