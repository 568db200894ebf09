"""Rendering the typed results: one function per format, all reading the same records.

A report is a list of blocks (:class:`Heading`, :class:`Table`, :class:`Paragraph`) made from
an :class:`~gripforce.runs.results.EvaluationReport` by :func:`report_blocks`; :func:`markdown`
and :func:`html_blocks` write blocks, :func:`terminal_lines` gives what ``gripforce evaluate``
prints. Nothing here parses text that was rendered before.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field

from gripforce.runs.results import (
    CoverageResult,
    Errors,
    EvaluationReport,
    FoldResult,
    SplitKind,
    SplitResult,
)
from gripforce.wrench import unit_digits

__all__ = [
    "Heading",
    "Table",
    "Paragraph",
    "Verdict",
    "verdict",
    "ap",
    "rmse_cell",
    "report_blocks",
    "markdown",
    "html_blocks",
    "terminal_lines",
    "cap_note",
]


def cap_note(unit: str) -> str:
    """What a label at the cap means, in the run's unit (a twist's label rule is in N m)."""
    load, default = (
        ("torque", "0.2 N m by default for a twist") if unit == "N m" else ("force", "35 N by default")
    )
    return (
        f"A label at the cap is a grip that held F_max at or above the {load} that maps to label 1 (the "
        f"label rule's f_max_norm_n, {default}): labels are clipped there, so it says the grip holds at "
        "least that much and no more (crosses in the scatter plots)."
    )


@dataclass(frozen=True)
class Heading:
    text: str


@dataclass(frozen=True)
class Table:
    header: list[str]
    rows: list[list[str]]


@dataclass(frozen=True)
class Paragraph:
    """Text in pieces; a piece marked strong is what a reader must not miss."""

    pieces: list[tuple[str, bool]] = field(default_factory=list)

    @classmethod
    def plain(cls, text: str) -> Paragraph:
        return cls([(text, False)])

    @property
    def text(self) -> str:
        return "".join(t for t, _ in self.pieces)


Block = Heading | Table | Paragraph


def ap(e: Errors | FoldResult, unit: str = "N") -> str:
    """A ± P in the report's one number format: newtons to two decimals (N m to four), A signed."""
    d = unit_digits(unit)
    return f"{e.accuracy_n:+.{d}f} ± {e.precision_n:.{d}f}"


def rmse_cell(e: Errors | None, unit: str = "N") -> str:
    """An RMSE in the report's number format; n/a where there is none."""
    return "n/a" if e is None or e.rmse_n is None else f"{e.rmse_n:.{unit_digits(unit)}f}"


@dataclass(frozen=True)
class Verdict:
    """The model's RMSE beside each baseline's, and whether it beats them all."""

    head: str
    who: str
    lost_to: list[str]
    robot_knows: bool
    """Whether a baseline it does not beat is one the robot knows without the sensor."""

    def paragraph(self, end: str = "") -> Paragraph:
        if not self.lost_to:
            return Paragraph([(f"{self.head}: {self.who} beats every baseline{end}", False)])
        tail = ", which the robot knows without the sensor" if self.robot_knows else ""
        return Paragraph(
            [
                (f"{self.head}: {self.who} ", False),
                ("does NOT beat", True),
                (f" {' and '.join(self.lost_to)}{tail}{end}", False),
            ]
        )

    def __str__(self) -> str:
        return self.paragraph().text


def verdict(split: SplitResult, who: str = "the model", unit: str = "N") -> Verdict:
    """The sentence of a split: its RMSE against every baseline's, and what it does not beat."""
    parts = [f"{b.what} {rmse_cell(b, unit)} {unit}" for b in split.baselines.values()]
    head = f"RMSE {rmse_cell(split, unit)} {unit} against {', '.join(parts)}"
    lost = [split.baselines[n].what for n in split.loses_to]
    return Verdict(head, who, lost, any(n != "constant" for n in split.loses_to))


def _per_part_table(split: SplitResult, model: str, u: str) -> Table:
    base = split.baselines
    header = ["part", "trials", "labels at the cap", f"{model} A ± P [{u}]", f"{model} RMSE [{u}]"]
    header += [f"{b.what}: RMSE [{u}]" for b in base.values()]
    rows = []
    for part, e in split.per_part.items():
        cells = [rmse_cell(b.per_part.get(part), u) for b in base.values()]
        rows.append([part, str(e.trials), str(e.labels_at_cap), ap(e, u), rmse_cell(e, u), *cells])
    rows.append(
        [
            "all",
            str(split.trials),
            str(split.labels_at_cap),
            ap(split, u),
            rmse_cell(split, u),
            *[rmse_cell(b, u) for b in base.values()],
        ]
    )
    return Table(header, rows)


def _moved(value: float | None, u: str) -> str:
    return "n/a (under 3 epochs)" if value is None else f"{value:.{unit_digits(u)}f}"


def _folds_table(folds: list[FoldResult], u: str) -> Table:
    header = [
        "fold",
        "trials",
        f"A ± P [{u}]",
        f"A over the last 3 epochs moved [{u}]",
        f"RMSE over the last 3 epochs moved [{u}]",
    ]
    rows = [
        [
            str(f.fold),
            str(f.trials),
            ap(f, u),
            _moved(f.last_accuracy_range_n, u),
            _moved(f.last_rmse_range_n, u),
        ]
        for f in folds
    ]
    return Table(header, rows)


def _coverage_blocks(cov: CoverageResult, u: str) -> list[Block]:
    lever = u == "mm"  # where a pull acts: no safe value, no margin below it
    what = "torque" if u == "N m" else "force"
    p = f"{cov.cv_precision_n:.{unit_digits(u)}f}"
    title = f"Coverage of the interval (mean ± {cov.k_sigma:g} sqrt(spread² + {p}²) {u}" + (
        ")" if lever else f"; safe {what} = lower bound - {cov.margin_n:g} {u})"
    )
    rows = [
        [
            part,
            str(c.trials),
            f"{100 * c.inside:.1f} %",
            f"{100 * c.below:.1f} %",
            *([] if lever else [f"{100 * c.below_safe:.1f} %"]),
        ]
        for part, c in cov.per_part.items()
    ]
    short = [part for part, c in cov.per_part.items() if part != "all" and c.inside < 0.9]
    note = (
        f"Fewer than 90 % of labels lie inside the nominal 95 % interval on {', '.join(short)}: "
        "the interval is too narrow for these parts."
        if short
        else "At least 90 % of labels lie inside the nominal 95 % interval on every part."
    )
    return [
        Heading(title),
        Table(
            ["part", "trials", "inside the interval", "below its lower bound"]
            + ([] if lever else [f"below the safe {what}"]),
            rows,
        ),
        Paragraph.plain(note),
    ]


def report_blocks(report: EvaluationReport) -> list[Block]:
    """The paper's "Training results" and "Generalization" tables: per part, the model beside the
    baselines scored on the same trials, the folds, the interval's coverage, then the truth and
    the noise floor."""
    model, u = report.model, report.unit
    blocks: list[Block] = []
    held = report.split(SplitKind.HELD_OUT)
    if held is not None:
        blocks += [
            Heading(
                "Training results (held-out folds: each trial predicted by the fold model that did not "
                "train on it)"
            ),
            _per_part_table(held, model, u),
            verdict(held, model, u).paragraph("."),
        ]
        if report.folds:
            blocks.append(_folds_table(report.folds, u))
    for kind in (SplitKind.UNSEEN, SplitKind.UNSEEN_SINGLE):
        split = report.split(kind)
        if split is None:
            continue
        blocks += [
            Heading(f"Generalization: {split.title}"),
            _per_part_table(split, model, u),
            verdict(split, model, u).paragraph("."),
        ]
        if split.coverage is not None:
            blocks += _coverage_blocks(split.coverage, u)
    rows = [
        [
            s.title,
            str(s.trials),
            ap(s, u),
            ap(s.against_truth, u) if s.against_truth else "n/a",
            ap(s.label_noise_floor, u) if s.label_noise_floor else "n/a",
            ap(s.baselines["constant"], u),
        ]
        for s in report.splits.values()
    ]
    blocks += [
        Heading(
            f"Against the true slip {'torque' if u == 'N m' else 'force'} (simulated rig) and the label "
            "noise floor"
        ),
        Table(
            [
                "split",
                "trials",
                f"model vs label [{u}]",
                f"model vs truth [{u}]",
                f"label vs truth (noise floor) [{u}]",
                f"constant predictor vs label [{u}]",
            ],
            rows,
        ),
    ]
    if any(s.labels_at_cap for s in report.splits.values()):
        blocks.append(Paragraph.plain(cap_note(u)))
    return blocks


def markdown(blocks: list[Block]) -> str:
    """Blocks as Markdown: ``###`` headings, pipe tables, paragraphs (strong pieces in bold)."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += [f"### {b.text}", ""]
        elif isinstance(b, Table):
            out += ["| " + " | ".join(b.header) + " |", "|" + "---|" * len(b.header)]
            out += ["| " + " | ".join(r) + " |" for r in b.rows]
            out.append("")
        else:
            out += ["".join(f"**{t}**" if strong else t for t, strong in b.pieces), ""]
    return "\n".join(out)


def html_blocks(blocks: list[Block]) -> str:
    """Blocks as HTML: ``h3``, ``table`` with a header row, ``p`` (strong pieces in ``strong``)."""
    out = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h3>{html.escape(b.text)}</h3>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{html.escape(c)}</th>" for c in b.header)
            body = "".join(
                "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in b.rows
            )
            out.append(f"<table><tr>{head}</tr>{body}</table>")
        else:
            text = "".join(
                f"<strong>{html.escape(t)}</strong>" if strong else html.escape(t) for t, strong in b.pieces
            )
            out.append(f"<p>{text}</p>")
    return "\n".join(out)


def terminal_lines(report: EvaluationReport) -> list[str]:
    """What ``gripforce evaluate`` prints: per split, A ± P, the noise floor, the verdict."""
    lines, u = [], report.unit
    for split in report.splits.values():
        line = f"{split.title}: {split.trials} trials, A ± P = {ap(split, u)} {u}"
        if split.label_noise_floor is not None:
            line += f", label noise floor ± {split.label_noise_floor.precision_n:.{unit_digits(u)}f} {u}"
        lines += [line, f"  {verdict(split, report.model, u)}"]
    return lines
