"""The paper's figure "Determination of the maximum pull force" for one recorded trial."""

from __future__ import annotations

from pathlib import Path

from gripforce.data.store import Dataset
from gripforce.errors import GripforceError
from gripforce.labels import TrialStatus

__all__ = ["plot_trial"]


def plot_trial(ds: Dataset, trial_id: int, out: Path) -> Path:
    """F_des and F_z over time, the epsilon band around F_des, T_slip and F_max marked, and the
    displacement z on a second axis; PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    row = ds.trial(trial_id)
    if "pull.npz" not in row.files:
        raise GripforceError(f"{ds.root}: trial {trial_id} has no pull log to plot ({row.outcome.fault or row.outcome.reason})")
    log = ds.pull(trial_id)
    eps = row.label_epsilon_n or ds.meta.labels.epsilon_n
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.fill_between(log.t, log.f_des - eps, log.f_des + eps, step="post", color="tab:blue", alpha=0.15,
                    label=f"F_des ± ε (ε = {eps:g} N)")
    ax.step(log.t, log.f_des, where="post", color="tab:blue", lw=1.2, label="F_des (commanded)")
    ax.plot(log.t, log.f_z, color="tab:orange", lw=0.6, label="F_z (measured)")
    o = row.outcome
    if o.t_slip_s is not None and o.f_max_n is not None:
        word = "T_slip" if o.status is TrialStatus.OK else "last tracked (censored)"
        ax.axvline(o.t_slip_s, color="tab:red", ls="--", lw=1, label=f"{word} = {o.t_slip_s:.3f} s")
        ax.plot([o.t_slip_s], [o.f_max_n], "o", color="tab:red", label=f"F_max = {o.f_max_n:.2f} N")
    if o.true_slip_force_n is not None:
        ax.axhline(o.true_slip_force_n, color="gray", ls=":", lw=1, label=f"true slip force {o.true_slip_force_n:.2f} N")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("force along z (N)")
    z_ax = ax.twinx()
    z_ax.plot(log.t, log.z, color="tab:green", lw=0.8, alpha=0.7)
    z_ax.set_ylabel("z (mm)", color="tab:green")
    g = row.grip
    ax.set_title(f"trial {trial_id}: {g.part} {g.face}, y={g.y_mm:g} z={g.z_mm:g} mm θ={g.theta_deg:g}°, "
                 f"F_G={g.grip_force_n:g} N; {o.status.value}", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
