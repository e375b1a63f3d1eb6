"""Every number and table that README.md and docs/*.md quote matches its results file."""

import json
from pathlib import Path

import pytest

from file_module import load_file

ROOT = Path(__file__).resolve().parents[1]


rd = load_file(ROOT / "scripts" / "render_docs.py")


def test_every_published_number_matches_its_results_file() -> None:
    problems = rd.check()
    assert not problems, "\n".join(map(str, problems)) + "\n(python scripts/render_docs.py)"


def test_the_documents_bind_numbers_to_results_files() -> None:
    bound = [rd.VALUE.findall(doc.read_text()) for doc in rd.documents()]
    assert sum(map(len, bound)) >= 30  # a check over no markers would pass vacuously


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A repository of one document and one results file, the text in agreement."""
    (tmp_path / "docs").mkdir()
    (tmp_path / "results.json").write_text(
        json.dumps(
            {"tick_us": 10.1575, "rows": [{"case": "a", "x": 0.25}, {"case": "b", "x": None}]}
        )
    )
    (tmp_path / "README.md").write_text(
        "The tick took <!-- value: results.json#tick_us | .1f -->10.2<!-- /value --> us.\n\n"
        "<!-- table: results.json#rows | case: case | share: x .0% -->\n\n"
        "| case | share |\n| --- | --- |\n| a | 25% |\n| b | - |\n\n<!-- /table -->\n"
    )
    return tmp_path


def test_the_check_passes_when_text_and_file_agree(tree: Path) -> None:
    assert rd.check(tree) == []


def test_a_changed_number_in_the_results_file_is_caught(tree: Path) -> None:
    data = json.loads((tree / "results.json").read_text())
    data["tick_us"] = 11.04
    (tree / "results.json").write_text(json.dumps(data))
    [problem] = rd.check(tree)
    assert problem.line == 1 and problem.text == "10.2" and problem.expected == "11.0"


def test_a_number_edited_by_hand_is_caught(tree: Path) -> None:
    readme = tree / "README.md"
    readme.write_text(readme.read_text().replace("| a | 25% |", "| a | 30% |"))
    [problem] = rd.check(tree)
    assert problem.binding == "table" and "| a | 25% |" in problem.expected


def test_render_rewrites_the_text_from_the_file(tree: Path) -> None:
    data = json.loads((tree / "results.json").read_text())
    data["rows"][1]["x"] = 0.5
    (tree / "results.json").write_text(json.dumps(data))
    text, differences = rd.render((tree / "README.md").read_text(), rd.Renderer(tree))
    assert len(differences) == 1 and "| b | 50% |" in text
    (tree / "README.md").write_text(text)
    assert rd.check(tree) == []


@pytest.mark.parametrize(
    ("path", "expected"),
    [
        ("rows[case=b].x", 2.0),
        ("rows.0.x", 1.0),
        ("rows[*].x@max", 2.0),
        ("rows[*].x@len", 2),
        ("m.k (s)", 3),
        ("m.'a.b, 0.1 kg'", 4),
    ],
)
def test_lookup(path: str, expected: float) -> None:
    data = {
        "rows": [{"case": "a", "x": 1.0}, {"case": "b", "x": 2.0}],
        "m": {"k (s)": 3, "a.b, 0.1 kg": 4},
    }
    assert rd.lookup(data, path) == expected


@pytest.mark.parametrize("path", ["rows[case=c].x", "nope", "rows.5", "rows@mean"])
def test_a_bad_path_is_refused(path: str) -> None:
    with pytest.raises(rd.BindingError):
        rd.lookup({"rows": [{"case": "a"}]}, path)


def test_formats_scale_and_mark_missing_values() -> None:
    assert rd.formatted(2.5e-5, ".1f *1e6") == "25.0"
    assert rd.formatted(None, ".3g") == "-"
    assert rd.formatted("143056e66ac4", ".7s") == "143056e"


def test_a_value_marker_may_not_open_a_line(tree: Path) -> None:
    readme = tree / "README.md"
    readme.write_text("<!-- value: results.json#tick_us | .1f -->10.2<!-- /value --> us\n")
    assert rd.check(tree) == [
        "README.md:1: a value marker opens the line, or its bar is not escaped in a table row"
    ]


def test_a_table_row_marker_must_escape_its_bar(tree: Path) -> None:
    readme = tree / "README.md"
    bare = "| tick | <!-- value: results.json#tick_us | .1f -->10.2<!-- /value --> |\n"
    escaped = bare.replace(" | .1f", " \\| .1f")
    readme.write_text("| case | us |\n|---|---|\n" + bare + escaped)
    assert rd.check(tree) == [
        "README.md:3: a value marker opens the line, or its bar is not escaped in a table row"
    ]


def test_a_marker_without_its_closing_comment_is_refused(tree: Path) -> None:
    readme = tree / "README.md"
    text = readme.read_text() + "and <!-- value: results.json#tick_us | .1f -->10.2\n"
    readme.write_text(text)
    line = len(text.splitlines())
    assert rd.check(tree) == [f"README.md:{line}: a marker without its closing comment"]


def test_a_value_in_a_table_cell_escapes_the_format_bar(tree: Path) -> None:
    readme = tree / "README.md"
    cell = "<!-- value: results.json#tick_us \\| .1f -->10.2<!-- /value -->"
    readme.write_text(f"| tick [us] |\n| --- |\n| {cell} |\n")
    assert rd.check(tree) == []
    readme.write_text(f"| tick [us] |\n| --- |\n| {cell.replace('10.2', '10.1')} |\n")
    [problem] = rd.check(tree)
    assert problem.text == "10.1" and problem.expected == "10.2"
