"""Sources by name: the registry, ``--operator SOURCE`` text, and the scenario's table.

A spec is either a path to a CSV recording or ``name[:key=value,...]`` with ``name`` in
:data:`SOURCES` and the keys of its ``[operator]`` table, e.g.
``back-and-forth:amplitude_m=0.04,period_s=4`` or ``human:seed=3``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, get_args

from pydantic import Field, TypeAdapter, ValidationError, model_validator

from bimanual.errors import InputError
from bimanual.operator.reactive import ReactiveHuman
from bimanual.operator.replay import CsvReplay
from bimanual.operator.source import Source, params_from_mapping
from bimanual.operator.synthetic import (
    RAMP_S,
    START_SMOOTH,
    START_STEP,
    BackAndForth,
    HumanOperator,
)
from bimanual.validation import (
    Integer,
    NonNegative,
    Positive,
    RenamedKeyError,
    StrictModel,
    Text,
    input_error,
    refuse_renamed,
    renamed_message,
    without_unit,
)

#: Every source by name; the name is the spec's prefix and the scenario table's ``kind``.
SOURCES: dict[str, type] = {
    "back-and-forth": BackAndForth,
    "human": HumanOperator,
    "reactive-human": ReactiveHuman,
    "csv": CsvReplay,
}


def make_source(kind: str, params: Mapping[str, Any], where: str = "operator") -> Source:
    """Build the source registered as ``kind`` from its parameters (checked, converted).

    The parameters are named as the scenario's ``[operator]`` table names them (with their
    unit: ``amplitude_m``); a former name is refused, naming the new one.
    """
    if kind not in SOURCES:
        raise InputError(f"{where}: unknown source {kind!r}; known: {', '.join(sorted(SOURCES))}")
    cls = SOURCES[kind]
    table = _SOURCE_TABLES[kind]
    try:
        refuse_renamed(table.renamed, params)
    except RenamedKeyError as exc:
        raise InputError(renamed_message(where, (), exc.old, exc.new)) from None
    keys = [k for k in table.model_fields if k != "kind"]
    unknown = sorted(set(params) - set(keys))
    if unknown:
        raise InputError(
            f"{where} {kind}: unknown parameter(s) {', '.join(unknown)}; known: "
            f"{', '.join(sorted(keys))}"
        )
    named = {_parameter(cls, key): value for key, value in params.items()}
    source: Source = cls(**params_from_mapping(cls, named, f"{where} {kind}"))
    return source


def _split_params(text: str, where: str) -> dict[str, str]:
    """Parse ``key=value,key=value`` into a dict, refusing empty or repeated keys."""
    params: dict[str, str] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise InputError(f"{where}: expected key=value, got {item.strip()!r}")
        if key in params:
            raise InputError(f"{where}: parameter {key!r} given twice")
        params[key] = value
    return params


def parse_operator_spec(text: str) -> Source:
    """Turn ``--operator`` text into a source.

    Parameters
    ----------
    text : str
        A CSV path (``*.csv`` or an existing file), or ``name`` or ``name:key=value,...``.

    Raises
    ------
    InputError
        For an unknown name, an unknown or malformed parameter, or a malformed file.
    """
    spec = text.strip()
    where = f"--operator {spec!r}"
    if not spec:
        raise InputError("--operator: empty spec")
    name, sep, rest = spec.partition(":")
    if name in SOURCES:
        params = _split_params(rest, where) if sep else {}
        return make_source(name, params, where)
    if spec.lower().endswith(".csv") or Path(spec).is_file():
        if not Path(spec).is_file():
            raise InputError(f"{where}: no such file")
        return CsvReplay(spec)
    raise InputError(
        f"{where}: not a CSV file nor a known source; known: {', '.join(sorted(SOURCES))}"
    )


#: How a synthetic source starts (:mod:`bimanual.operator.synthetic`).
Start = Literal["step", "smooth"]
assert get_args(Start) == (START_STEP, START_SMOOTH), "Start must list synthetic's starts"
_START_DOC = (
    '[-] "step": the paper\'s start at full speed (a velocity jump at t = 0); '
    '"smooth": from rest, ramped in over ramp_s'
)


class BackAndForthTable(StrictModel):
    """``[operator]`` of ``kind = "back-and-forth"`` (:class:`BackAndForth`)."""

    owner: ClassVar[str | None] = "back-and-forth operator"
    renamed: ClassVar[Mapping[str, str]] = {
        "amplitude": "amplitude_m",
        "period": "period_s",
        "duration": "duration_s",
    }

    kind: Literal["back-and-forth"] = Field(description="the paper's motion along the device Y")
    amplitude_m: NonNegative = Field(0.03, description="A [m], each way, device frame")
    period_s: Positive = Field(4.0, description="T [s], one full back-and-forth")
    duration_s: Positive = Field(10.0, description="t_f [s], length of the motion")
    start: Start = Field("step", description=_START_DOC)
    ramp_s: Positive = Field(RAMP_S, description="[s] ramp-in length of the smooth start")


class HumanTable(StrictModel):
    """``[operator]`` of ``kind = "human"`` (:class:`HumanOperator`)."""

    owner: ClassVar[str | None] = "human operator"
    renamed: ClassVar[Mapping[str, str]] = {
        "duration": "duration_s",
        "extent": "extent_m",
        "reach_min": "reach_min_s",
        "reach_max": "reach_max_s",
        "dwell_min": "dwell_min_s",
        "dwell_max": "dwell_max_s",
        "tremor_amplitude": "tremor_amplitude_m",
    }

    kind: Literal["human"] = Field(description="minimum-jerk reaches, dwells and tremor")
    seed: Integer = Field(0, ge=0, description="[-] seed of the schedule: one seed, one operator")
    duration_s: Positive = Field(20.0, description="[s] length of the motion")
    extent_m: Positive = Field(0.03, description="[m] half side of the targets' box, device frame")
    reach_min_s: Positive = Field(0.4, description="[s] shortest reach")
    reach_max_s: Positive = Field(1.2, description="[s] longest reach")
    dwell_min_s: NonNegative = Field(0.1, description="[s] shortest pause between reaches")
    dwell_max_s: NonNegative = Field(0.8, description="[s] longest pause between reaches")
    tremor_amplitude_m: NonNegative = Field(2e-4, description="[m] bound of the tremor per axis")
    tremor_min_hz: Positive = Field(8.0, description="[Hz] lowest tremor frequency")
    tremor_max_hz: Positive = Field(12.0, description="[Hz] highest tremor frequency")
    tremor_components: Integer = Field(3, ge=1, description="[-] sinusoids per axis")
    start: Start = Field("step", description=_START_DOC)
    ramp_s: Positive = Field(RAMP_S, description="[s] ramp-in length of the tremor's fade-in")

    @model_validator(mode="after")
    def _ranges(self) -> HumanTable:
        for lo, hi in (
            ("reach_min_s", "reach_max_s"),
            ("dwell_min_s", "dwell_max_s"),
            ("tremor_min_hz", "tremor_max_hz"),
        ):
            if getattr(self, lo) > getattr(self, hi):
                raise ValueError(f"need {lo} <= {hi}, got {getattr(self, lo)}, {getattr(self, hi)}")
        return self


class ReactiveHumanTable(HumanTable):
    """``[operator]`` of ``kind = "reactive-human"`` (:class:`ReactiveHuman`): the human
    operator's plan, held by an arm the rendered force pushes (``[human_arm]``)."""

    owner: ClassVar[str | None] = "reactive human operator"

    kind: Literal["reactive-human"] = Field(  # type: ignore[assignment]
        description="a human operator's plan, held by a seeded arm that feels the force"
    )


class CsvTable(StrictModel):
    """``[operator]`` of ``kind = "csv"`` (:class:`CsvReplay`)."""

    owner: ClassVar[str | None] = "csv operator"

    kind: Literal["csv"] = Field(description="a recorded motion, resampled")
    path: Text = Field(min_length=1, description="the CSV recording (see read_csv)")


#: The ``[operator]`` table: one source, tagged by ``kind``.
OperatorTable = Annotated[
    BackAndForthTable | HumanTable | ReactiveHumanTable | CsvTable, Field(discriminator="kind")
]

#: Each table model by the source it builds.
_TABLE_SOURCES: dict[type[StrictModel], type] = {
    BackAndForthTable: BackAndForth,
    HumanTable: HumanOperator,
    ReactiveHumanTable: ReactiveHuman,
    CsvTable: CsvReplay,
}
assert {get_args(m.model_fields["kind"].annotation)[0] for m in _TABLE_SOURCES} == set(SOURCES)

_OPERATOR = TypeAdapter(OperatorTable)
#: Each table model by its source's name (the spec's prefix, the table's ``kind``).
_SOURCE_TABLES: dict[str, type[StrictModel]] = {
    get_args(m.model_fields["kind"].annotation)[0]: m for m in _TABLE_SOURCES
}


def source_from_table(table: StrictModel) -> Source:
    """The source a validated ``[operator]`` table describes.

    The source's parameters are the table's keys without their unit suffix
    (``amplitude_m`` is ``BackAndForth.amplitude``) where the source names them so.
    """
    cls = _TABLE_SOURCES[type(table)]
    params = table.model_dump(exclude={"kind"})
    source: Source = cls(**{_parameter(cls, key): value for key, value in params.items()})
    return source


def _parameter(cls: type, key: str) -> str:
    """The parameter of source ``cls`` that the table's ``key`` sets (``ramp_s`` keeps its name)."""
    names = {f.name for f in dataclasses.fields(cls)}
    return key if key in names else without_unit(key)


def from_mapping(table: Mapping[str, Any]) -> Source:
    """Build a source from the scenario's ``[operator]`` table: ``kind`` plus its parameters."""
    where = "[operator]"
    try:
        model = _OPERATOR.validate_python(dict(table))
    except ValidationError as exc:
        raise input_error(exc, where, dict(table), listing="parameter(s)") from None
    return source_from_table(model)
