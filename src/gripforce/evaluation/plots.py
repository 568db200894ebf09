"""The report's figures: the paper's histogram of (l - p) with its Gaussian fit, and the
scatter of prediction against label."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["histogram", "learning_plot", "scatter"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def histogram(labels: np.ndarray, predictions: np.ndarray, scale: float, title: str, out: Path) -> Path:
    """Histogram of (l - p) in N with the Gaussian of the same mean and sample std."""
    plt = _plt()
    d = (labels - predictions) * scale
    mu, sd = float(d.mean()), float(d.std(ddof=1)) if d.size > 1 else 0.0
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    bins = max(10, min(60, d.size // 8))
    ax.hist(d, bins=bins, density=True, color="tab:blue", alpha=0.6, label="l - p")
    if sd > 0:
        x = np.linspace(d.min(), d.max(), 200)
        ax.plot(x, np.exp(-0.5 * ((x - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi)), color="tab:red",
                label=f"Gaussian: {mu:.2f} ± {sd:.2f} N")
    ax.set_xlabel("label - prediction (N)")
    ax.set_ylabel("density")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def scatter(labels: np.ndarray, predictions: np.ndarray, parts: list[str], scale: float, title: str, out: Path) -> Path:
    """Prediction against label in N, one colour per part, with the identity line."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(4.6, 4.4))
    for part in dict.fromkeys(parts):
        m = np.array([p == part for p in parts])
        ax.scatter(labels[m] * scale, predictions[m] * scale, s=8, alpha=0.6, label=part)
    lo, hi = 0.0, scale
    ax.plot([lo, hi], [lo, hi], color="gray", lw=1)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("label F_max (N)")
    ax.set_ylabel("prediction (N)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, markerscale=2)
    fig.tight_layout()
    fig.savefig(out, dpi=90)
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
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
