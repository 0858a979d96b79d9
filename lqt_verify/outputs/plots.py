"""Light inline-SVG plots for the HTML report (matplotlib, Agg backend).

Every function returns an SVG *fragment* (the ``<svg>`` element, without the XML header or
DOCTYPE) that can be pasted into HTML as is. Text is kept as SVG text (``svg.fonttype = none``)
so the files stay small and no font is embedded or fetched; element ids are salted per figure so
several plots can share one page. Long series are downsampled to at most :data:`MAX_POINTS`
points (min/max-preserving) to keep the report light.
"""

from __future__ import annotations

import io
import itertools
import re
from typing import Mapping, Sequence

import numpy as np

__all__ = ["pyplot", "figure_to_svg", "eigenvalue_plot", "tracking_plot", "generic_plot", "downsample", "MAX_POINTS"]

#: maximum number of points drawn per series
MAX_POINTS = 300
_counter = itertools.count()


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def figure_to_svg(fig) -> str:
    """Render ``fig`` to an inline SVG fragment and close it."""
    import matplotlib

    plt = pyplot()
    buf = io.StringIO()
    salt = f"lqt{next(_counter)}x{id(fig):x}"
    # set and restore the two SVG parameters directly: rc_context deep-copies every rcParam per figure
    old = {k: matplotlib.rcParams[k] for k in ("svg.fonttype", "svg.hashsalt")}
    matplotlib.rcParams.update({"svg.fonttype": "none", "svg.hashsalt": salt})
    try:
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    finally:
        matplotlib.rcParams.update(old)
    plt.close(fig)
    text = buf.getvalue()
    start = text.find("<svg")
    text = text[start:] if start >= 0 else text
    text = re.sub(r"\s*<metadata>.*?</metadata>", "", text, count=1, flags=re.S)
    # drop ids nothing refers to (matplotlib's "figure_1", "axes_1", … repeat in every figure)
    refs = set(re.findall(r'#([A-Za-z_][\w.\-]*)', text))
    text = re.sub(r'\sid="([^"]+)"', lambda m: m.group(0) if m.group(1) in refs else "", text)
    # scale with the page: drop fixed pt size, keep the viewBox
    text = re.sub(r'(<svg[^>]*?)\swidth="[^"]*"\sheight="[^"]*"', r'\1 class="plot"', text, count=1)
    return text


def downsample(x, y, max_points: int = MAX_POINTS):
    """Reduce (x, y) to about ``max_points`` points keeping each bucket's min and max of y."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.shape[0]
    if n <= max_points:
        return x, y
    buckets = max(max_points // 2, 1)
    size = -(-n // buckets)  # ceil
    pad = buckets * size - n
    yy = np.where(np.isfinite(y), y, 0.0)  # non-finite samples never decide a bucket's extremes
    yy = np.concatenate([yy, np.full(pad, yy[-1])]).reshape(buckets, size)
    base = np.arange(buckets) * size
    idx = np.concatenate([base + np.argmin(yy, axis=1), base + np.argmax(yy, axis=1), [0, n - 1]])
    idx = np.unique(np.clip(idx, 0, n - 1))
    return x[idx], y[idx]


def eigenvalue_plot(groups: Mapping[str, Sequence[complex]], *, title: str = "Eigenvalues") -> str:
    """Eigenvalues of several matrices in the complex plane with the unit circle.

    ``groups`` maps a legend label (e.g. ``"open loop A"``, ``"closed loop A − B Kx"``,
    ``"estimator (I − L_o C) A"``) to its eigenvalues.
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    th = np.linspace(0, 2 * np.pi, 361)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8, label="unit circle")
    markers = ["x", "o", "s", "^", "D"]
    lim = 1.05
    for i, ((label, ev), mk) in enumerate(zip(groups.items(), itertools.cycle(markers))):
        ev = np.asarray(ev, dtype=complex).reshape(-1)
        if ev.size == 0:
            continue
        lim = max(lim, 1.05 * float(np.max(np.abs(ev))))
        if mk == "x":
            ax.scatter(ev.real, ev.imag, marker=mk, s=36, color=f"C{i}", label=label)
        else:
            ax.scatter(ev.real, ev.imag, marker=mk, s=36, facecolors="none", edgecolors=f"C{i}", label=label)
    ax.axhline(0, color="0.85", lw=0.6)
    ax.axvline(0, color="0.85", lw=0.6)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("Re z")
    ax.set_ylabel("Im z")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    fig.subplots_adjust(left=0.15, right=0.97, top=0.92, bottom=0.11)  # fixed margins: see tracking_plot
    return figure_to_svg(fig)


def tracking_plot(trajectories: Mapping[str, object], *, title: str, output_labels: Sequence[str],
                  input_labels: Sequence[str], time_label: str = "t") -> str:
    """Three rows: tracked outputs against the reference, tracking errors, inputs.

    ``trajectories`` maps a law name (``"preview (15)"``, ``"extrapolation (17)"``) to a
    :class:`~lqt_verify.simulation.Trajectory` simulated on the same reference.
    """
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9.6, 6.6), sharex=True)
    styles = ["-", "--", ":"]
    first = next(iter(trajectories.values()))
    t = np.asarray(first.t)
    ref = np.asarray(first.reference)
    for i in range(ref.shape[1]):
        xs, ys = downsample(t, ref[:, i])
        axes[0].plot(xs, ys, color="k", lw=0.9, ls=":", label=f"r: {output_labels[i]}" if i < 4 else None)
    for (law, tr), ls in zip(trajectories.items(), itertools.cycle(styles)):
        tt = np.asarray(tr.t)
        for i in range(tr.y_r.shape[1]):
            xs, ys = downsample(tt, tr.y_r[:, i])
            axes[0].plot(xs, ys, ls=ls, color=f"C{i}", lw=1.1,
                         label=f"{output_labels[i]} — {law}" if i < 4 else None)
            xs, ys = downsample(tt, tr.e[:, i])
            axes[1].plot(xs, ys, ls=ls, color=f"C{i}", lw=1.1,
                         label=f"e {output_labels[i]} — {law}" if i < 4 else None)
        for j in range(tr.u.shape[1]):
            xs, ys = downsample(tt[:-1], tr.u[:, j])
            axes[2].plot(xs, ys, ls=ls, color=f"C{j}", lw=1.1,
                         label=f"{input_labels[j]} — {law}" if j < 4 else None)
    axes[0].set_ylabel("tracked output")
    axes[1].set_ylabel("error e = Cr x − r")
    axes[2].set_ylabel("input u")
    axes[2].set_xlabel(time_label)
    axes[0].set_title(title, fontsize=10)
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=6.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, framealpha=0.7)
    # fixed margins (room for the legends on the right) instead of tight_layout, which costs a second
    # full text-layout pass per figure: measured, it was a third of the report's rendering time
    fig.subplots_adjust(left=0.08, right=0.72, top=0.95, bottom=0.08, hspace=0.12)
    return figure_to_svg(fig)


def generic_plot(spec: Mapping) -> str:
    """A check's ``details["plots"]`` entry: ``{"title", "kind", "x", "series", "xlabel", "ylabel"}``.

    ``kind`` is ``"line"``, ``"semilogy"`` or ``"loglog"``. Non-positive values are dropped from
    log axes (they cannot be drawn); non-finite values are dropped everywhere.
    """
    plt = pyplot()
    kind = spec.get("kind", "line")
    if kind not in ("line", "semilogy", "loglog"):
        raise ValueError(f"plot kind: expected 'line', 'semilogy' or 'loglog', found {kind!r}")
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    x = np.asarray(spec.get("x", []), dtype=float)
    for label, ys in dict(spec.get("series", {})).items():
        y = np.asarray(ys, dtype=float)
        xx = x if x.shape == y.shape else np.arange(y.shape[0], dtype=float)
        ok = np.isfinite(xx) & np.isfinite(y)
        if kind in ("semilogy", "loglog"):
            ok &= y > 0
        if kind == "loglog":
            ok &= xx > 0
        xs, yv = downsample(xx[ok], y[ok])
        ax.plot(xs, yv, marker="." if xs.size <= 60 else None, lw=1.1, label=str(label))
    if kind in ("semilogy", "loglog"):
        ax.set_yscale("log")
    if kind == "loglog":
        ax.set_xscale("log")
    ax.set_xlabel(str(spec.get("xlabel", "")))
    ax.set_ylabel(str(spec.get("ylabel", "")))
    ax.set_title(str(spec.get("title", "")), fontsize=10)
    ax.grid(True, lw=0.3, which="both")
    if spec.get("series"):
        ax.legend(fontsize=7, loc="upper right")
    fig.subplots_adjust(left=0.13, right=0.97, top=0.90, bottom=0.16)  # fixed margins: see tracking_plot
    return figure_to_svg(fig)
