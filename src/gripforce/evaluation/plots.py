"""The report's figures: the paper's histogram of (l - p) with its Gaussian fit, the scatter
of prediction against label, each fold's training curves, and the learning curve.

Every figure is drawn at the size the report shows it (its width in inches times DPI is its
width in px, the HTML shows it at most that wide), with 11 pt text: readable at a glance."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gripforce.wrench import unit_digits

__all__ = ["histogram", "learning_plot", "scatter", "training_curves", "DPI"]

DPI = 100
"""Dots per inch of every figure: a 5.2 in figure is 520 px, the report's figure width."""


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update(
        {
            "font.size": 11,
            "axes.titlesize": 11,
            "axes.labelsize": 11,
            "legend.fontsize": 10,
            "xtick.labelsize": 10,
            "ytick.labelsize": 10,
        }
    )
    return plt


def histogram(
    labels: np.ndarray, predictions: np.ndarray, scale: float, title: str, out: Path, unit: str = "N"
) -> Path:
    """Histogram of (l - p) in N (a twist's in N m) with the Gaussian of the same mean and sample std."""
    plt = _plt()
    d = (labels - predictions) * scale
    mu, sd = float(d.mean()), float(d.std(ddof=1)) if d.size > 1 else 0.0
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    bins = max(10, min(60, d.size // 8))
    ax.hist(d, bins=bins, density=True, color="tab:blue", alpha=0.6, label="l - p")
    if sd > 0:
        x = np.linspace(d.min(), d.max(), 200)
        ax.plot(
            x,
            np.exp(-0.5 * ((x - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi)),
            color="tab:red",
            label=f"Gaussian: {mu:.{unit_digits(unit)}f} ± {sd:.{unit_digits(unit)}f} {unit}",
        )
    ax.set_xlabel(f"label - prediction ({unit})")
    ax.set_ylabel("density")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


LEGEND_ROWS = 12
"""The most parts a scatter's legend lists inside its axes; more go beside them, in columns."""


def scatter(
    labels: np.ndarray,
    predictions: np.ndarray,
    parts: list[str],
    scale: float,
    title: str,
    out: Path,
    unit: str = "N",
) -> Path:
    """Prediction against label in N, one colour per part, with the identity line. Labels at
    the top of the label range (F_max at or above the force that maps to label 1, where labels
    are clipped: the grip holds at least that much) are drawn as crosses and counted in the legend."""
    plt = _plt()
    capped = labels >= 1.0 - 1e-6
    names, of = list(dict.fromkeys(parts)), np.asarray(parts)
    entries = len(names) + int(capped.any())
    # a legend of many parts (a campaign of generated ones) goes beside the axes, in columns of
    # at most LEGEND_ROWS, so that it neither hides the points nor overflows the figure
    columns = 0 if entries <= LEGEND_ROWS else -(-entries // LEGEND_ROWS)
    fig, ax = plt.subplots(figsize=(5.2 + 1.9 * columns, 4.8))
    for i, part in enumerate(names):
        m = (of == part) & ~capped
        # the colour cycle has 10: a marker per ten parts tells the eleventh from the first
        marker = "osD^v"[i // 10 % 5]
        ax.scatter(labels[m] * scale, predictions[m] * scale, s=10, alpha=0.6, marker=marker, label=part)
    if capped.any():
        ax.scatter(
            labels[capped] * scale,
            predictions[capped] * scale,
            s=30,
            marker="x",
            color="black",
            label=f"label at the {scale:g} {unit} cap ({int(capped.sum())})",
        )
    lo, hi = 0.0, scale * 1.02
    ax.plot([lo, hi], [lo, hi], color="gray", lw=1)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel(f"label {'M_max' if unit == 'N m' else 'F_max'} ({unit})")
    ax.set_ylabel(f"prediction ({unit})")
    ax.set_title(title)
    if columns:
        ax.legend(markerscale=1.5, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, ncol=columns)
    else:
        ax.legend(markerscale=1.5, loc="upper left", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def learning_plot(rows: list[dict], title: str, out: Path) -> Path:
    """RMSE on the unseen parts against the number of training trials (log axis): the model,
    each baseline fitted on the same trials, and the label noise floor."""
    plt = _plt()
    n = [r["trials"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    model = [r["rmse_n"] for r in rows]
    ax.plot(n, model, "o-", color="tab:blue", lw=2, label=rows[0]["model"])
    top = 1.25 * max(model + [r["baselines"].get("fg_line", 0.0) for r in rows])
    for (b, what), style in zip(rows[0]["baseline_names"].items(), ("s--", "^--", "v--")):
        values = [r["baselines"][b] for r in rows]
        if max(values) > top:  # the training mean is far above the rest: named, not drawn
            what = f"{what}: {min(values):.2f}-{max(values):.2f} N, above the plot"
        ax.plot(n, values, style, color="0.4", label=what)
    floors = [r["noise_floor_rmse_n"] for r in rows]
    if all(f is not None for f in floors):
        ax.plot(n, floors, ":", color="tab:red", label="label noise floor")
    ax.set_ylim(0, top)
    ax.set_xscale("log")
    ax.set_xlabel("training trials")
    ax.set_ylabel("RMSE on the unseen parts [N]")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def training_curves(histories: dict[int, list[dict]], title: str, out: Path) -> Path:
    """Per fold and epoch: the training loss, the RMSE on the held-out fold and on the inner
    validation split (where the run chose its epoch on one), and the learning rate."""
    plt = _plt()
    fig, (loss_ax, err_ax, lr_ax) = plt.subplots(1, 3, figsize=(10.4, 3.6))
    for k, (fold, rows) in enumerate(sorted(histories.items())):
        if not rows:
            continue
        colour = f"C{k % 10}"
        epochs = [r["epoch"] + 1 for r in rows]
        loss_ax.plot(epochs, [r["train_loss"] for r in rows], "-", color=colour, label=f"fold {fold}")
        err_ax.plot(
            epochs,
            [r.get("rmse_n", float("nan")) for r in rows],
            "o-",
            color=colour,
            ms=3,
            label=f"fold {fold} held-out",
        )
        inner = [r.get("select_rmse_n") for r in rows]
        if any(v is not None for v in inner):
            err_ax.plot(
                epochs,
                [float("nan") if v is None else v for v in inner],
                "--",
                color=colour,
                label=f"fold {fold} inner validation",
            )
        lr_ax.plot(epochs, [r.get("lr", float("nan")) for r in rows], "-", color=colour, label=f"fold {fold}")
    loss_ax.set(xlabel="epoch", ylabel="training loss (MSE, labels)")
    err_ax.set(xlabel="epoch", ylabel="RMSE [N]")
    lr_ax.set(xlabel="epoch", ylabel="learning rate")
    for ax in (loss_ax, lr_ax):  # log where every value is positive (a warm-up may start at 0)
        values = [v for line in ax.get_lines() for v in line.get_ydata() if np.isfinite(v)]
        if values and min(values) > 0:
            ax.set_yscale("log")
    for ax in (loss_ax, err_ax, lr_ax):
        ax.grid(alpha=0.3)
    err_ax.legend(fontsize=10)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out
