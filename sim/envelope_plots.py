"""A campaign's figures: success rate over two axes (heatmaps), along each varied axis, and the
distributions of slip and squeeze (DIR/envelope-*.png)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_CATEGORIES = 10  # an axis with more distinct values is binned
AXES = ("mu", "box_mass", "box_push_peak_n", "arm_push_peak_n", "noise", "latency_ms", "scenario")


def levels(values: list) -> tuple[list, list[str]]:
    """Per row its level index, and the level labels: the distinct values, or 8 equal bins of a
    numeric axis with more than MAX_CATEGORIES values."""
    numeric = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    distinct = sorted({v for v in values if v is not None}, key=lambda x: (isinstance(x, str), x))
    if len(numeric) == len(values) and len(distinct) > MAX_CATEGORIES:
        edges = np.linspace(min(numeric), max(numeric), 9)
        idx = np.clip(np.searchsorted(edges, numeric, side="right") - 1, 0, 7)
        return list(idx), [f"{edges[i]:.3g}-{edges[i + 1]:.3g}" for i in range(8)]
    labels = ["none" if v is None else (f"{v:.3g}" if isinstance(v, float) else str(v)) for v in distinct]
    index = {v: k for k, v in enumerate(distinct)}
    return [index.get(v) for v in values], labels


def heatmap(rows: list[dict], x: str, y: str, path: Path, title: str) -> Path:
    xi, xl = levels([r.get(x) for r in rows])
    yi, yl = levels([r.get(y) for r in rows])
    ok, n = np.zeros((len(yl), len(xl))), np.zeros((len(yl), len(xl)))
    for r, a, b in zip(rows, xi, yi):
        if a is not None and b is not None:
            n[b, a] += 1
            ok[b, a] += bool(r["pass"])
    rate = np.where(n > 0, ok / np.maximum(n, 1), np.nan)
    fig, ax = plt.subplots(figsize=(1.0 + 0.8 * len(xl), 1.2 + 0.5 * len(yl)))
    im = ax.imshow(rate, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for b in range(len(yl)):
        for a in range(len(xl)):
            if n[b, a]:
                ax.text(a, b, f"{ok[b, a]:.0f}/{n[b, a]:.0f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(xl)), xl, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(yl)), yl, fontsize=7)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, label="success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def axes_rates(rows: list[dict], path: Path, title: str) -> Path:
    varied = [a for a in AXES if len({str(r.get(a)) for r in rows}) > 1]
    fig, axs = plt.subplots(max(1, len(varied)), 1, figsize=(8, 1.8 * max(1, len(varied))), squeeze=False)
    for ax, a in zip(axs[:, 0], varied):
        idx, labels = levels([r.get(a) for r in rows])
        ok, n = np.zeros(len(labels)), np.zeros(len(labels))
        for r, k in zip(rows, idx):
            if k is not None:
                n[k] += 1
                ok[k] += bool(r["pass"])
        ax.bar(range(len(labels)), np.where(n > 0, ok / np.maximum(n, 1), 0), color="tab:green")
        ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel(a, fontsize=8)
    axs[0, 0].set_title(title + ": success rate along each axis", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def distributions(rows: list[dict], path: Path, title: str) -> Path:
    ok = [r for r in rows if r.get("error") is None]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.5))
    for passed, color in ((True, "tab:green"), (False, "tab:red")):
        slip = [
            max(r["box_slip_mm"], 1e-3) for r in ok if bool(r["pass"]) == passed and r.get("box_slip_mm") is not None
        ]
        if slip:
            a1.hist(slip, bins=np.logspace(-3, 3.5, 40), color=color, alpha=0.6, label="pass" if passed else "fail")
        squeeze = [s for r in ok if bool(r["pass"]) == passed for s in (r.get("squeeze_mean_n") or []) if s is not None]
        if squeeze:
            a2.hist(squeeze, bins=30, color=color, alpha=0.6, label="pass" if passed else "fail")
    a1.set_xscale("log")
    a1.set_xlabel("box slip on the plates [mm]")
    a1.set_ylabel("runs")
    a2.set_xlabel("mean true squeeze per load phase [N]")
    for a in (a1, a2):
        a.legend(fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot(campaign, rows: list[dict], out: Path) -> list[Path]:
    out = Path(out)
    if not rows:
        return []
    paths = []
    for x, y in campaign.heatmaps:
        paths.append(heatmap(rows, x, y, out / f"envelope-{x}-{y}.png", f"{campaign.name}: {y} x {x}"))
    paths.append(axes_rates(rows, out / "envelope-axes.png", campaign.name))
    paths.append(distributions(rows, out / "envelope-distributions.png", campaign.name))
    return paths
