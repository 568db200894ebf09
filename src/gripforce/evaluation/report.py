"""The report of an evaluation: the paper's tables in Markdown and JSON, its figures, and one
self-contained HTML page with all of it."""

from __future__ import annotations

import base64
import html
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripforce.evaluation.evaluate import Evaluation, summarize, verdict
from gripforce.evaluation.plots import histogram, scatter, training_curves
from gripforce.evaluation.predictions import write_predictions
from gripforce.runs import Run

__all__ = ["Comparison", "write_report", "markdown_tables", "compare_runs"]


def _ap(e: dict[str, Any]) -> str:
    """A ± P in the report's one number format: newtons to two decimals, A signed."""
    return f"{e['accuracy_n']:+.2f} ± {e['precision_n']:.2f}"


def _moved(fold: dict[str, Any], key: str) -> str:
    return f"{fold[key]:.2f}" if key in fold else "n/a (under 3 epochs)"


def _rmse(e: dict[str, Any]) -> str:
    return f"{e['rmse_n']:.2f}"


def _split_title(name: str, entry: dict[str, Any]) -> str:
    return (
        f"{name[:-1]}: the model of fold {entry['fold']})" if "fold" in entry and name.endswith(")") else name
    )


def per_part_table(entry: dict[str, Any], model_name: str) -> list[str]:
    """Markdown lines: a row per part and one for all, with its trials, its labels at the force
    cap, the model's A ± P and RMSE, and each baseline's RMSE on the same trials."""
    base = entry["baselines"]
    lines = [
        "| part | trials | labels at the cap | "
        + model_name
        + " A ± P [N] | "
        + model_name
        + " RMSE [N] | "
        + " | ".join(f"{b['what']}: RMSE [N]" for b in base.values())
        + " |",
        "|---|---|---|---|---|" + "---|" * len(base),
    ]
    rows = [
        (part, e, {n: b["per_part"].get(part) for n, b in base.items()})
        for part, e in entry["per_part"].items()
    ]
    rows.append(("all", entry, base))
    for part, e, bases in rows:
        cap = e.get("labels_at_cap", "")
        cells = [_rmse(b) if b else "n/a" for b in bases.values()]
        lines.append(
            f"| {part} | {e.get('trials', '')} | {cap} | {_ap(e)} | {_rmse(e)} | " + " | ".join(cells) + " |"
        )
    return lines


def markdown_tables(summary: dict[str, Any], model_name: str) -> str:
    """The paper's "Training results" and "Generalization" tables: per part, the model beside the
    baselines scored on the same trials, then the truth and the noise floor."""
    lines = []
    splits = summary["splits"]
    if "held-out folds" in splits:
        s = splits["held-out folds"]
        lines += [
            "### Training results (held-out folds: each trial predicted by the fold model that did not train "
            "on it)",
            "",
        ]
        lines += per_part_table(s, model_name)
        lines += ["", verdict(s, model_name) + ".", ""]
        if summary["folds"]:
            lines += [
                "| fold | trials | A ± P [N] | A over the last 3 epochs moved [N] | RMSE over the last 3 "
                "epochs moved [N] |",
                "|---|---|---|---|---|",
            ]
            lines += [
                f"| {f['fold']} | {f['trials']} | {_ap(f)} | {_moved(f, 'last_accuracy_range_n')} | "
                f"{_moved(f, 'last_rmse_range_n')} |"
                for f in summary["folds"]
            ]
            lines.append("")
    for name in ("unseen parts (ensemble)", "unseen parts (single model)"):
        if name not in splits:
            continue
        s = splits[name]
        lines += [f"### Generalization: {_split_title(name, s)}", ""]
        lines += per_part_table(s, model_name)
        lines += ["", verdict(s, model_name) + ".", ""]
        if "coverage" in s:
            lines += coverage_table(s["coverage"])
    lines += [
        "### Against the true slip force (simulated rig) and the label noise floor",
        "",
        "| split | trials | model vs label [N] | model vs truth [N] | label vs truth (noise floor) [N] | "
        "constant predictor vs label [N] |",
        "|---|---|---|---|---|---|",
    ]
    for name, s in splits.items():
        truth = _ap(s["against_truth"]) if "against_truth" in s else "n/a"
        floor = _ap(s["label_noise_floor"]) if "label_noise_floor" in s else "n/a"
        lines.append(
            f"| {_split_title(name, s)} | {s['trials']} | {_ap(s)} | {truth} | {floor} | "
            f"{_ap(s['baselines']['constant'])} |"
        )
    if any(s.get("labels_at_cap") for s in splits.values()):
        lines += [
            "",
            "A label at the cap is a grip that held F_max at or above the force that maps to label 1 (the "
            "label "
            "rule's f_max_norm_n, 35 N by default): labels are clipped there, so it says the grip holds at "
            "least "
            "that much and no more (crosses in the scatter plots).",
        ]
    return "\n".join(lines) + "\n"


def coverage_table(cov: dict[str, Any]) -> list[str]:
    """Markdown lines: per part, the share of labels inside the predictor's interval, below its
    lower bound, and below the safe force (lower bound minus the margin)."""
    k, m, p = cov["k_sigma"], cov["margin_n"], cov["cv_precision_n"]
    lines = [
        f"### Coverage of the interval (mean ± {k:g} sqrt(spread² + {p:.2f}²) N; safe force = lower bound - "
        f"{m:g} N)",
        "",
        "| part | trials | inside the interval | below its lower bound | below the safe force |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {part} | {c['trials']} | {100 * c['inside']:.1f} % | {100 * c['below']:.1f} % | "
        f"{100 * c['below_safe']:.1f} % |"
        for part, c in cov["per_part"].items()
    ]
    short = [part for part, c in cov["per_part"].items() if part != "all" and c["inside"] < 0.9]
    lines += [
        "",
        (
            f"Fewer than 90 % of labels lie inside the nominal 95 % interval on {', '.join(short)}: the "
            "interval is too "
            "narrow for these parts."
            if short
            else "At least 90 % of labels lie inside the nominal 95 % interval on every part."
        ),
        "",
    ]
    return lines


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


@dataclass(frozen=True)
class WrittenReport:
    """What :func:`write_report` wrote: the summary (report.json's content) and the files."""

    summary: dict[str, Any]
    paths: dict[str, Path]
    """"json", "markdown", "html" and "predictions"."""


def write_report(ev: Evaluation, out: Path) -> WrittenReport:
    """Write report.json, report.md, each fold's training curves, one histogram and one scatter
    per split, report.html, and every scored trial to predictions.csv."""
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(ev)
    model_name = ev.info["config"]["model"] + (" (theta)" if ev.info["config"].get("theta") else "")
    figures: list[tuple[str, Path]] = []
    if any(ev.histories.values()):
        figures.append(
            (
                "training curves per fold (fold-k/history.csv)",
                training_curves(ev.histories, f"{model_name}: training curves", out / "training-curves.png"),
            )
        )
    for s in ev.splits:
        slug, title = _slug(s.name), _split_title(s.name, summary["splits"][s.name])
        figures.append(
            (
                f"{title}: distribution of l - p",
                histogram(
                    s.labels, s.predictions, ev.scale, f"{model_name}, {title}", out / f"hist-{slug}.png"
                ),
            )
        )
        figures.append(
            (
                f"{title}: prediction against label",
                scatter(
                    s.labels,
                    s.predictions,
                    s.parts,
                    ev.scale,
                    f"{model_name}, {title}",
                    out / f"scatter-{slug}.png",
                ),
            )
        )
    summary["model"] = model_name
    summary["figures"] = [p.name for _, p in figures]
    (out / Run.REPORT_JSON).write_text(json.dumps(summary, indent=1))
    md = (
        f"# Evaluation of {ev.run}\n\n"
        + _provenance_md(ev.info)
        + "\n"
        + markdown_tables(summary, model_name)
    )
    md += "\n" + "\n".join(f"![{html.escape(t)}]({p.name})" for t, p in figures) + "\n"
    (out / "report.md").write_text(md)
    (out / "report.html").write_text(_html(ev, summary, model_name, figures))
    predictions = write_predictions(ev, out / "predictions.csv")
    return WrittenReport(
        summary,
        {
            "json": out / Run.REPORT_JSON,
            "markdown": out / "report.md",
            "html": out / "report.html",
            "predictions": predictions,
        },
    )


def provenance(info: dict[str, Any]) -> list[tuple[str, str]]:
    """What was evaluated on what, as (label, value) pairs in words (Markdown and HTML alike)."""
    cfg = info["config"]
    args = ", ".join(f"{k} {v}" for k, v in cfg.get("model_args", {}).items()) or "its defaults"
    inputs = (
        ", ".join(n for n, on in (("theta", cfg.get("theta")), ("F_G", cfg.get("grip_force"))) if on)
        or "the images only"
    )
    prior = {
        "none": "none (the paper's plain output)",
        "fg_line": "the line in F_G",
        "configuration": "F_G, surface and theta",
    }
    chosen = cfg.get("selection", "the held-out fold (a run from before inner selection)")
    return [
        (
            "dataset",
            f"{info['dataset']} (fingerprint {info['data_fingerprint'][:16]}, {info['rig']} rig, images "
            f"{info['image_size'][0]}x{info['image_size'][1]})",
        ),
        (
            "trained on",
            f"fingerprint {info['run_data_fingerprint'][:16]}, folds {', '.join(map(str, info['folds']))}",
        ),
        (
            "model",
            f"{cfg['model']} ({args}); inputs: {inputs}; correction over "
            f"{prior.get(cfg.get('prior', 'fg_line' if cfg.get('fg_prior') else 'none'), cfg.get('prior'))}; "
            f"input {cfg['input_size'][0]}x{cfg['input_size'][1]}",
        ),
        (
            "training",
            f"{cfg['epochs']} epochs, {cfg.get('optimizer', 'sgd')} lr {cfg['lr']:g} "
            f"({cfg.get('lr_schedule', 'constant')}), SAM "
            f"{'on (rho ' + format(cfg['rho'], 'g') + ')' if cfg['sam'] else 'off'}, "
            "epoch kept: "
            f"{'the last' if chosen == 'last' else 'lowest inner-validation error' if chosen == 'inner' else chosen}",
        ),
        ("gripforce", str(info["gripforce"])),
    ]


def _provenance_md(info: dict[str, Any]) -> str:
    return "".join(f"- {label}: {value}\n" for label, value in provenance(info))


def _table_html(md_table: str) -> str:
    """A Markdown table or heading block as HTML (the report's own tables only)."""
    out = []
    rows = md_table.splitlines()
    in_table = False
    for line in rows:
        if line.startswith("### "):
            if in_table:
                out.append("</table>")
                in_table = False
            out.append(f"<h3>{html.escape(line[4:])}</h3>")
        elif line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if all(set(c) <= set("-") for c in cells):
                continue
            if not in_table:
                out.append("<table>")
                in_table = True
                out.append("<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cells) + "</tr>")
            else:
                out.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in cells) + "</tr>")
        elif not line.strip() and in_table:
            out.append("</table>")
            in_table = False
        elif line.strip():
            text = html.escape(line).replace("does NOT beat", "<strong>does NOT beat</strong>")
            out.append(f"<p>{text}</p>")
    if in_table:
        out.append("</table>")
    return "\n".join(out)


def _html(ev: Evaluation, summary: dict[str, Any], model_name: str, figures: list[tuple[str, Path]]) -> str:
    info = ev.info
    imgs = "\n".join(
        f'<figure><img alt="{html.escape(t)}" src="data:image/png;base64,{base64.b64encode(p.read_bytes()).decode()}">'
        f"<figcaption>{html.escape(t)}</figcaption></figure>"
        for t, p in figures
    )
    prov = "".join(
        f"<li><b>{html.escape(label)}</b>: {html.escape(value)}</li>" for label, value in provenance(info)
    )
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>gripforce evaluation: {html.escape(model_name)}</title>
<style>body{{font-family:sans-serif;font-size:16px;line-height:1.45;max-width:1100px;margin:2em auto;padding:0 1.5em;color:#222}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 10px;text-align:right}}td{{white-space:nowrap}}
td:first-child,th:first-child{{text-align:left}}th{{background:#eee}}figure{{display:inline-block;margin:8px;vertical-align:top}}
figcaption{{font-size:15px;color:#444}}img{{max-width:100%;height:auto}}code{{background:#f3f3f3}}</style></head>
<body><h1>Evaluation of {html.escape(model_name)}</h1>
<p>Run <code>{html.escape(str(ev.run))}</code>. Errors as the paper gives them: accuracy A = mean(l - p) and precision
P = sample std of (l - p), both times {ev.scale:g} N, shown as A ± P. A positive A predicts less than the label.</p>
<ul>{prov}</ul>
{_table_html(markdown_tables(summary, model_name))}
<h2>Figures</h2>
{imgs}
</body></html>
"""


@dataclass(frozen=True)
class Comparison:
    """Several evaluated runs side by side: one table (a row per run, then one per baseline),
    each run's sentence against the baselines, and the config fields in which the runs differ."""

    header: list[str]
    rows: list[list[str]]
    verdicts: list[str]
    config_header: list[str]
    config_rows: list[list[str]]

    def markdown(self) -> str:
        def table(header: list[str], rows: list[list[str]]) -> list[str]:
            return ["| " + " | ".join(header) + " |", "|---" * len(header) + "|"] + [
                "| " + " | ".join(r) + " |" for r in rows
            ]

        lines = table(self.header, self.rows)
        if self.verdicts:
            lines += ["", "On the unseen parts:", ""] + [f"- {v}" for v in self.verdicts]
        if self.config_rows:
            lines += ["", "Where the runs' configs differ:", ""] + table(self.config_header, self.config_rows)
        return "\n".join(lines) + "\n"

    def html(self) -> str:
        def table(header: list[str], rows: list[list[str]]) -> str:
            head = "".join(f"<th>{html.escape(c)}</th>" for c in header)
            body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
            return f"<table><tr>{head}</tr>{body}</table>"

        verdicts = "".join(
            f"<li>{html.escape(v).replace('does NOT beat', '<strong>does NOT beat</strong>')}</li>"
            for v in self.verdicts
        )
        config = (
            f"<h2>Where the runs' configs differ</h2>{table(self.config_header, self.config_rows)}"
            if self.config_rows
            else ""
        )
        return (
            f'<!doctype html><html><head><meta charset="utf-8"><title>gripforce: runs compared</title><style>'
            "body{font-family:sans-serif;font-size:16px;margin:2em;color:#222}table{border-collapse:collapse;margin:1em 0}"
            "td,th{border:1px solid #bbb;padding:4px 10px;text-align:right;white-space:nowrap}"
            "td:first-child,th:first-child,td:nth-child(2),th:nth-child(2){text-align:left}th{background:#eee}</style>"
            f"</head><body><h1>Runs compared (A ± P and RMSE in N)</h1>{table(self.header, self.rows)}"
            f"<h2>On the unseen parts</h2><ul>{verdicts}</ul>{config}</body></html>\n"
        )


def compare_runs(reports: list[tuple[str, dict[str, Any]]]) -> Comparison:
    """Set several runs' evaluations side by side: held-out folds, A ± P per unseen part, all
    unseen parts with RMSE, and the label noise floor, per run; then the baselines of the first
    run that has them (runs of one dataset share its training trials, hence its baselines);
    then the config fields in which the runs differ."""
    unseen_of = {run: r["splits"].get("unseen parts (ensemble)", {}) for run, r in reports}
    parts: list[str] = []
    for unseen in unseen_of.values():
        parts += [p for p in unseen.get("per_part", {}) if p not in parts]
    header = (
        ["run", "model", "held-out A ± P", "held-out RMSE"]
        + [f"{p} A ± P" for p in parts]
        + ["unseen A ± P", "unseen RMSE", "noise floor RMSE"]
    )

    def row(run: str, model: str, held: dict | None, unseen: dict, floor: dict | None) -> list[str]:
        return (
            [run, model, _ap(held) if held else "n/a", _rmse(held) if held else "n/a"]
            + [_ap(unseen["per_part"][p]) if p in unseen.get("per_part", {}) else "n/a" for p in parts]
            + [
                _ap(unseen) if unseen else "n/a",
                _rmse(unseen) if unseen else "n/a",
                _rmse(floor) if floor else "n/a",
            ]
        )

    rows, verdicts = [], []
    for run, r in reports:
        unseen = unseen_of[run]
        rows.append(
            row(run, r["model"], r["splits"].get("held-out folds"), unseen, unseen.get("label_noise_floor"))
        )
        if unseen.get("baselines"):
            verdicts.append(f"{run}: {verdict(unseen, r['model'])}.")
    first = next(
        (r for _, r in reports if r["splits"].get("unseen parts (ensemble)", {}).get("baselines")), None
    )
    if first is not None:
        held_base = first["splits"].get("held-out folds", {}).get("baselines", {})
        for name, b in first["splits"]["unseen parts (ensemble)"]["baselines"].items():
            rows.append(row("baseline", b["what"], held_base.get(name), b, None))
    configs = [(run, r.get("info", {}).get("config", {})) for run, r in reports]
    keys = sorted({k for _, c in configs for k in c})
    differ = [k for k in keys if len({json.dumps(c.get(k), sort_keys=True) for _, c in configs}) > 1]
    config_rows = (
        [
            [run] + [json.dumps(c.get(k)) if not isinstance(c.get(k), str) else c[k] for k in differ]
            for run, c in configs
        ]
        if differ
        else []
    )
    return Comparison(header, rows, verdicts, ["run"] + differ, config_rows)
