"""MATLAB .fis files: round trip, the shipped rule bases, and every malformed case."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fuzzy_reference import random_system

from bimanual.errors import InputError
from bimanual.fuzzy import read_fis, shipped_fis, write_fis

# Tables III and IV as docs/sources.md, 'Fuzzy rule tables', transcribes them:
# rows |e| L, M, S, ZO; columns |de| L, M, S, ZO.
TABLES = {
    "paper_dkp": "M S M M / L M L L / L M L L / L M L ZO",
    "paper_dkd": "S M ZO ZO / M M S ZO / L L S S / L L S ZO",
}
ORDER = ["L", "M", "S", "ZO"]


@pytest.mark.parametrize("name", sorted(TABLES))
def test_shipped_rule_base_is_the_paper_table(name: str) -> None:
    system = read_fis(shipped_fis(name))
    names = [mf.name for mf in system.inputs[0].sets]
    table = {}
    for rule in system.rules:
        e, de = (names[i - 1] for i in rule.antecedent)
        table[(e, de)] = system.outputs[0].sets[rule.consequent[0] - 1].name
    rows = [row.split() for row in TABLES[name].split("/")]
    expected = {(e, d): rows[i][j] for i, e in enumerate(ORDER) for j, d in enumerate(ORDER)}
    assert table == expected
    for var in (*system.inputs, *system.outputs):
        assert var.range == (0.0, 1.0)
        assert [(mf.kind, mf.params[0]) for mf in var.sets] == [("gaussmf", 0.15)] * 4


@pytest.mark.parametrize("defuzz", ["centroid", "centre-of-sets", "sampled-centroid"])
def test_round_trip_same_outputs(tmp_path: Path, defuzz: str) -> None:
    system = random_system(
        seed=21, kinds=["gaussmf", "trimf", "trapmf"], and_method="prod"
    ).with_defuzz(defuzz)
    path = tmp_path / "sys.fis"
    write_fis(system, path)
    back = read_fis(path)
    assert back == system
    x = np.random.default_rng(0).random((300, 2))
    np.testing.assert_array_equal(back.evaluate(x), system.evaluate(x))


GOOD = """[System]
Name='t'
Type='mamdani'
Version=2.0
NumInputs=1
NumOutputs=1
NumRules=2
AndMethod='min'
OrMethod='max'
ImpMethod='min'
AggMethod='max'
DefuzzMethod='centroid'

[Input1]
Name='x'
Range=[0 1]
NumMFs=2
MF1='lo':'trimf',[0 0 1]
MF2='hi':'trapmf',[0 0.5 1 1]

[Output1]
Name='y'
Range=[0 1]
NumMFs=2
MF1='lo':'gaussmf',[0.2 0]
MF2='hi':'gaussmf',[0.2 1]

[Rules]
1, 2 (1) : 1
2, 1 (0.5) : 1
"""

# (case, text to replace, replacement, the line the message must name, words it must contain);
# the line is given by its text in the broken file, "" meaning line 1.
MALFORMED = [
    ("no system section", "[System]", "[Sys]", "[Sys]", "unknown section"),
    ("text before sections", "[System]", "junk\n[System]", "junk", "before the first section"),
    ("missing key", "NumInputs=1\n", "", "[System]", "lacks NumInputs"),
    ("not key=value", "Version=2.0", "Version 2.0", "Version 2.0", "key=value"),
    ("bad integer", "NumRules=2", "NumRules=two", "NumRules=two", "integer"),
    ("unquoted string", "AndMethod='min'", "AndMethod=min", "AndMethod=min", "quoted"),
    ("sugeno refused", "Type='mamdani'", "Type='sugeno'", "Type='sugeno'", "not supported"),
    (
        "prod implication",
        "ImpMethod='min'",
        "ImpMethod='prod'",
        "ImpMethod='prod'",
        "not supported",
    ),
    ("unknown and method", "AndMethod='min'", "AndMethod='avg'", "[System]", "and_method"),
    ("unknown defuzz", "DefuzzMethod='centroid'", "DefuzzMethod='mom'", "[System]", "defuzz"),
    ("missing input section", "[Input1]", "[Input2]", "NumInputs=1", "[Input1] is missing"),
    ("extra input section", "[Output1]", "[Input2]\nName='z'\n[Output1]", "[Input2]", "beyond"),
    (
        "bad range",
        "Range=[0 1]\nNumMFs=2\nMF1='lo'",
        "Range=[0]\nNumMFs=2\nMF1='lo'",
        "Range=[0]",
        "two",
    ),
    (
        "empty range",
        "Range=[0 1]\nNumMFs=2\nMF1='lo'",
        "Range=[1 0]\nNumMFs=2\nMF1='lo'",
        "Range=[1 0]",
        "lo < hi",
    ),
    (
        "mf syntax",
        "MF1='lo':'trimf',[0 0 1]",
        "MF1='lo' trimf [0 0 1]",
        "MF1='lo' trimf",
        "MF1 must read",
    ),
    ("unknown mf type", "'lo':'trimf'", "'lo':'sigmf'", "'sigmf'", "unknown type 'sigmf'"),
    (
        "wrong param count",
        "'trimf',[0 0 1]",
        "'trimf',[0 1]",
        "'trimf',[0 1]",
        "takes 3 parameters",
    ),
    ("unsorted params", "'trimf',[0 0 1]", "'trimf',[1 0 0.5]", "[1 0 0.5]", "non-decreasing"),
    ("bad number", "'trimf',[0 0 1]", "'trimf',[0 zero 1]", "zero", "numbers"),
    ("zero sigma", "'gaussmf',[0.2 0]", "'gaussmf',[0 0]", "[0 0]", "sigma"),
    ("missing mf", "MF2='hi':'trapmf',[0 0.5 1 1]\n", "", "[Input1]", "lacks MF2"),
    ("rule count", "2, 1 (0.5) : 1\n", "", "[Rules]", "NumRules=2"),
    ("rule syntax", "2, 1 (0.5) : 1", "2 1 0.5 1", "2 1 0.5 1", "rule must read"),
    ("rule undefined input", "2, 1 (0.5) : 1", "2 1, 1 (0.5) : 1", "2 1, 1", "2 inputs"),
    ("rule undefined set", "2, 1 (0.5) : 1", "3, 1 (0.5) : 1", "3, 1", "set 3 of input 'x'"),
    (
        "rule undefined output set",
        "2, 1 (0.5) : 1",
        "2, 5 (0.5) : 1",
        "2, 5",
        "set 5 of output 'y'",
    ),
    ("rule bad connection", "2, 1 (0.5) : 1", "2, 1 (0.5) : 3", "2, 1 (0.5) : 3", "connection"),
    ("rule bad weight", "2, 1 (0.5) : 1", "2, 1 (1.5) : 1", "2, 1 (1.5)", "weight"),
    ("negated consequent", "2, 1 (0.5) : 1", "2, -1 (0.5) : 1", "2, -1", "not supported"),
    ("unknown section", "[Rules]", "[Rulez]", "[Rulez]", "unknown section"),
    (
        "input range width overflows",
        "Range=[0 1]\nNumMFs=2\nMF1='lo'",
        "Range=[-1e308 1e308]\nNumMFs=2\nMF1='lo'",
        "Range=[-1e308",
        "width overflows float64",
    ),
    (
        "output range width overflows",
        "Range=[0 1]\nNumMFs=2\nMF1='lo':'gaussmf'",
        "Range=[-1e308 1e308]\nNumMFs=2\nMF1='lo':'gaussmf'",
        "Range=[-1e308",
        "width overflows float64",
    ),
    (
        "output samples overflow",
        "Range=[0 1]\nNumMFs=2\nMF1='lo':'gaussmf'",
        "Range=[-1e307 1e307]\nNumMFs=2\nMF1='lo':'gaussmf'",
        "Range=[-1e307",
        "101 sampled points sum beyond float64",
    ),
]


def _line_of(text: str, needle: str) -> int:
    if not needle:
        return 1
    return next(n for n, line in enumerate(text.splitlines(), 1) if needle in line)


def test_good_file_reads(tmp_path: Path) -> None:
    path = tmp_path / "good.fis"
    path.write_text(GOOD)
    system = read_fis(path)
    assert [r.weight for r in system.rules] == [1.0, 0.5]


@pytest.mark.parametrize(
    ("what", "old", "new", "named", "words"), MALFORMED, ids=[m[0] for m in MALFORMED]
)
def test_malformed_file_is_refused(
    tmp_path: Path, what: str, old: str, new: str, named: str, words: str
) -> None:
    assert old in GOOD, what
    text = GOOD.replace(old, new, 1)
    line = _line_of(text, named)
    path = tmp_path / "bad.fis"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        read_fis(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}:{line}: "), message
    assert words in message, message


@pytest.mark.parametrize("defuzz", ["centroid", "centre-of-sets", "sampled-centroid"])
def test_the_widest_accepted_range_defuzzifies_to_finite_values(
    tmp_path: Path, defuzz: str
) -> None:
    # 101 * 1e306 < 1.8e308: accepted, and every method stays finite over the inputs
    text = GOOD.replace("Range=[0 1]\nNumMFs=2\nMF1='lo':'gaussmf'",
                        "Range=[-1e306 1e306]\nNumMFs=2\nMF1='lo':'gaussmf'")  # fmt: skip
    path = tmp_path / "wide.fis"
    path.write_text(text)
    system = read_fis(path).with_defuzz(defuzz)
    values = system.evaluate(np.linspace(0.0, 1.0, 11)[:, None])
    assert np.all(np.isfinite(values))
