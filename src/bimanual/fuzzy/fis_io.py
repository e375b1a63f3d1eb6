"""MATLAB ``.fis`` text files: read and write Mamdani systems with gaussmf, trimf, trapmf.

The format is sections of ``key=value`` lines::

    [System]              Name, Type='mamdani', NumInputs, NumOutputs, NumRules,
                          AndMethod, OrMethod, ImpMethod='min', AggMethod='max', DefuzzMethod
    [Input1] / [Output1]  Name, Range=[lo hi], NumMFs, MF1='name':'gaussmf',[sigma c], ...
    [Rules]               one rule a line: "in1 in2 ..., out1 ... (weight) : connection"
                          (set indices 1-based, 0 = any, negative = NOT; connection 1 = AND,
                          2 = OR)

``DefuzzMethod='centroid'`` is read as the exact continuous centroid; this project's other
methods are written by name (``centre-of-sets``, ``sampled-centroid``; MATLAB itself knows
neither). Every malformed line is refused with a one-line :class:`InputError` naming the
file and line number.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from bimanual.errors import InputError
from bimanual.fuzzy.membership import MembershipFunction
from bimanual.fuzzy.system import FuzzySystem, Rule, Variable, check_sampled_range
from bimanual.validation import read_text

_SECTION = re.compile(r"^\[(System|Input\s*(\d+)|Output\s*(\d+)|Rules)\]$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-\d\s]+),([-\d\s]+)\(\s*([^)]*)\)\s*:\s*(\d+)$")
_SUPPORTED = {"Type": "mamdani", "ImpMethod": "min", "AggMethod": "max"}


@dataclass
class _Section:
    header: str
    line: int
    keys: dict[str, tuple[str, int]] = field(default_factory=dict)
    rules: list[tuple[str, int]] = field(default_factory=list)


class _Reader:
    """Parse state: the file name for messages and the sections in order."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.sections: list[_Section] = []

    def fail(self, line: int, message: str) -> InputError:
        return InputError(f"{self.path}:{line}: {message}")

    def parse(self, text: str) -> None:
        for number, raw in enumerate(text.splitlines(), start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("["):
                if not _SECTION.match(line):
                    raise self.fail(number, f"unknown section {line!r}")
                self.sections.append(_Section(re.sub(r"\s+", "", line[1:-1]), number))
            elif not self.sections:
                raise self.fail(number, "text before the first section")
            elif self.sections[-1].header == "Rules":
                self.sections[-1].rules.append((line, number))
            else:
                key, sep, value = line.partition("=")
                if not sep or not key.strip():
                    raise self.fail(number, f"expected key=value, got {line!r}")
                self.sections[-1].keys[key.strip()] = (value.strip(), number)


def _get(reader: _Reader, sec: _Section, key: str) -> tuple[str, int]:
    if key not in sec.keys:
        raise reader.fail(sec.line, f"[{sec.header}] lacks {key}")
    return sec.keys[key]


def _string(reader: _Reader, sec: _Section, key: str) -> str:
    value, line = _get(reader, sec, key)
    if len(value) < 2 or value[0] != "'" or value[-1] != "'":
        raise reader.fail(line, f"{key} must be a quoted string, got {value}")
    return value[1:-1]


def _int(reader: _Reader, sec: _Section, key: str) -> int:
    value, line = _get(reader, sec, key)
    try:
        return int(value)
    except ValueError:
        raise reader.fail(line, f"{key} must be an integer, got {value!r}") from None


def _floats(reader: _Reader, text: str, line: int, what: str) -> list[float]:
    try:
        return [float(v) for v in text.replace(",", " ").split()]
    except ValueError:
        raise reader.fail(line, f"{what}: not a list of numbers: [{text}]") from None


def _variable(reader: _Reader, sec: _Section) -> Variable:
    name = _string(reader, sec, "Name")
    rng_text, rng_line = _get(reader, sec, "Range")
    if not (rng_text.startswith("[") and rng_text.endswith("]")):
        raise reader.fail(rng_line, f"Range must be [lo hi], got {rng_text}")
    rng = _floats(reader, rng_text[1:-1], rng_line, "Range")
    if len(rng) != 2:
        raise reader.fail(rng_line, f"Range must have two numbers, got {len(rng)}")
    sets = []
    for k in range(1, _int(reader, sec, "NumMFs") + 1):
        text, line = _get(reader, sec, f"MF{k}")
        match = _MF.match(text)
        if not match:
            raise reader.fail(line, f"MF{k} must read 'name':'type',[params], got {text}")
        params = _floats(reader, match.group(3), line, f"MF{k}")
        try:
            sets.append(MembershipFunction(match.group(1), match.group(2), tuple(params)))
        except InputError as exc:
            raise reader.fail(line, str(exc)) from None
    try:
        return Variable(name, (rng[0], rng[1]), tuple(sets))
    except InputError as exc:
        raise reader.fail(rng_line, str(exc)) from None


def _rule(reader: _Reader, text: str, line: int, n_in: int, n_out: int) -> Rule:
    match = _RULE.match(text)
    if not match:
        raise reader.fail(line, f"rule must read 'in ..., out ... (weight) : 1|2', got {text!r}")
    ante = [int(v) for v in match.group(1).split()]
    cons = [int(v) for v in match.group(2).split()]
    if len(ante) != n_in or len(cons) != n_out:
        raise reader.fail(
            line,
            f"rule has {len(ante)} inputs and {len(cons)} outputs; "
            f"the system has {n_in} and {n_out}",
        )
    weight = _floats(reader, match.group(3), line, "rule weight")
    if len(weight) != 1:
        raise reader.fail(line, f"rule weight must be one number, got ({match.group(3)})")
    if match.group(4) not in ("1", "2"):
        raise reader.fail(line, f"rule connection must be 1 (AND) or 2 (OR), got {match.group(4)}")
    try:
        return Rule(tuple(ante), tuple(cons), weight[0], "and" if match.group(4) == "1" else "or")
    except InputError as exc:
        raise reader.fail(line, str(exc)) from None


def _numbered(reader: _Reader, sys_sec: _Section, kind: str) -> list[_Section]:
    """The sections ``[Input1]`` .. ``[InputN]`` (or Output) that ``NumInputs`` announces."""
    count = _int(reader, sys_sec, f"Num{kind}s")
    found = {s.header: s for s in reader.sections if s.header.startswith(kind)}
    missing = [f"[{kind}{k}]" for k in range(1, count + 1) if f"{kind}{k}" not in found]
    if missing:
        line = sys_sec.keys[f"Num{kind}s"][1]
        raise reader.fail(line, f"Num{kind}s={count} but section {missing[0]} is missing")
    extra = sorted(set(found) - {f"{kind}{k}" for k in range(1, count + 1)})
    if extra:
        raise reader.fail(found[extra[0]].line, f"section [{extra[0]}] beyond Num{kind}s={count}")
    return [found[f"{kind}{k}"] for k in range(1, count + 1)]


def read_fis(path: str | Path) -> FuzzySystem:
    """Read a Mamdani system from a MATLAB ``.fis`` file (module docstring).

    Raises
    ------
    InputError
        One line naming the file and line for any malformed, unsupported or inconsistent
        content: unknown membership type, a rule naming an undefined input or set, ...
    """
    reader = _Reader(Path(path))
    reader.parse(read_text(path, ".fis"))
    by_name = {s.header: s for s in reader.sections}
    if "System" not in by_name:
        raise reader.fail(1, "no [System] section")
    sys_sec = by_name["System"]
    for key, wanted in _SUPPORTED.items():
        value = _string(reader, sys_sec, key).lower()
        if value != wanted:
            raise reader.fail(
                sys_sec.keys[key][1], f"{key}={value!r} is not supported (only {wanted!r})"
            )
    inputs = [_variable(reader, s) for s in _numbered(reader, sys_sec, "Input")]
    output_secs = _numbered(reader, sys_sec, "Output")
    outputs = [_variable(reader, s) for s in output_secs]
    for sec, var in zip(output_secs, outputs, strict=True):
        try:
            check_sampled_range(var)  # at the Range line, before the system checks it again
        except InputError as exc:
            raise reader.fail(sec.keys["Range"][1], str(exc)) from None
    rules_sec = by_name.get("Rules")
    lines = rules_sec.rules if rules_sec else []
    n_rules = _int(reader, sys_sec, "NumRules")
    if len(lines) != n_rules:
        where = rules_sec.line if rules_sec else sys_sec.keys["NumRules"][1]
        raise reader.fail(where, f"NumRules={n_rules} but [Rules] has {len(lines)} rules")
    rules = [_rule(reader, t, n, len(inputs), len(outputs)) for t, n in lines]
    for (_, line), rule in zip(lines, rules, strict=True):
        _check_rule_sets(reader, line, rule, inputs, outputs)
    methods = {
        key: _string(reader, sys_sec, key) for key in ("AndMethod", "OrMethod", "DefuzzMethod")
    }
    name = _string(reader, sys_sec, "Name")
    try:
        return FuzzySystem(
            inputs=tuple(inputs),
            outputs=tuple(outputs),
            rules=tuple(rules),
            and_method=methods["AndMethod"],
            or_method=methods["OrMethod"],
            defuzz=methods["DefuzzMethod"],
            name=name,
        )
    except InputError as exc:
        # Rules and variables are checked above; what is left is one of the methods.
        raise reader.fail(sys_sec.line, str(exc)) from None


def _check_rule_sets(
    reader: _Reader, line: int, rule: Rule, inputs: list[Variable], outputs: list[Variable]
) -> None:
    for var, idx in zip(inputs, rule.antecedent, strict=True):
        if abs(idx) > len(var.sets):
            raise reader.fail(
                line, f"rule names set {abs(idx)} of input {var.name!r}, which has {len(var.sets)}"
            )
    for var, idx in zip(outputs, rule.consequent, strict=True):
        if idx < 0:
            raise reader.fail(line, "negated consequents (NOT in THEN) are not supported")
        if abs(idx) > len(var.sets):
            raise reader.fail(
                line, f"rule names set {abs(idx)} of output {var.name!r}, which has {len(var.sets)}"
            )


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    # repr() round-trips a float exactly, so write -> read gives the same system.
    return " ".join(repr(float(v)) for v in values)


def _variable_lines(header: str, var: Variable) -> list[str]:
    lines = [
        f"[{header}]",
        f"Name='{var.name}'",
        f"Range=[{_fmt(var.range)}]",
        f"NumMFs={len(var.sets)}",
    ]
    lines += [
        f"MF{k}='{mf.name}':'{mf.kind}',[{_fmt(mf.params)}]" for k, mf in enumerate(var.sets, 1)
    ]
    return [*lines, ""]


def write_fis(system: FuzzySystem, path: str | Path) -> None:
    """Write ``system`` as a MATLAB ``.fis`` text file that :func:`read_fis` reads back exactly."""
    lines = [
        "[System]",
        f"Name='{system.name}'",
        "Type='mamdani'",
        "Version=2.0",
        f"NumInputs={len(system.inputs)}",
        f"NumOutputs={len(system.outputs)}",
        f"NumRules={len(system.rules)}",
        f"AndMethod='{system.and_method}'",
        f"OrMethod='{system.or_method}'",
        "ImpMethod='min'",
        "AggMethod='max'",
        f"DefuzzMethod='{system.defuzz}'",
        "",
    ]
    for k, var in enumerate(system.inputs, 1):
        lines += _variable_lines(f"Input{k}", var)
    for k, var in enumerate(system.outputs, 1):
        lines += _variable_lines(f"Output{k}", var)
    lines.append("[Rules]")
    for r in system.rules:
        ante = " ".join(str(a) for a in r.antecedent)
        cons = " ".join(str(c) for c in r.consequent)
        lines.append(f"{ante}, {cons} ({r.weight!r}) : {1 if r.connection == 'and' else 2}")
    Path(path).write_text("\n".join(lines) + "\n")


def shipped_fis(name: str) -> Path:
    """Path of a rule base shipped in ``bimanual/data/fuzzy`` (``"paper_dkp"``, ...)."""
    path = Path(str(resources.files("bimanual") / "data" / "fuzzy" / f"{name}.fis"))
    if not path.is_file():
        known = sorted(p.stem for p in path.parent.glob("*.fis"))
        raise InputError(f"no shipped rule base {name!r} (shipped: {', '.join(known)})")
    return path


def resolve_fis(name_or_path: str | Path) -> Path:
    """A shipped rule-base name or a path to a ``.fis`` file, as a path."""
    text = str(name_or_path)
    if text.endswith(".fis") or "/" in text or "\\" in text:
        if not Path(text).is_file():
            raise InputError(f"no such .fis file: {text}")
        return Path(text)
    return shipped_fis(text)
