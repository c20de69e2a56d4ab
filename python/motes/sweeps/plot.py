"""Pictures of a sweep's results (``motes sweep --plot METRIC``).

A metric against one swept key is a line: the mean over the seeds (a key
named ``seed``) with their spread, lowest to highest, as a band; against
two keys, a heatmap of the mean over the seeds. Other swept keys are
averaged over (the title says which). Runs along one ``run`` dimension
(``--zip``, ``--samples``) are points, coloured by the second key if there
is one. A vector metric is drawn by one component: ``center_of_mass.y``.
Failed runs count as missing.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Any

import numpy as np

from motes._errors import InputError

__all__ = ["plot_sweep"]


def _is_seed(key: str) -> bool:
    return key.rsplit(".", 1)[-1].endswith("seed")


def _metric(ds: Any, metric: str) -> tuple[Any, str]:
    """The metric's data (a component picked), masked where runs did not
    finish, and its label."""
    name, _, part = metric.partition(".")
    if name not in ds.data_vars or name in ("status", "error"):
        known = [v for v in ds.data_vars if v not in ("status", "error")]
        raise InputError(f"--plot {metric}: no metric {name!r}; the sweep has: {', '.join(known)}")
    data = ds[name]
    if "axis" in data.dims:
        if part not in list(ds["axis"].values):
            raise InputError(
                f"--plot {metric}: {name} is a vector; name a component, as in {name}.y "
                f"(one of {', '.join(str(a) for a in ds['axis'].values)})"
            )
        data = data.sel(axis=part)
    elif part:
        raise InputError(f"--plot {metric}: {name} is a number, it has no component {part!r}")
    extra = [d for d in data.dims if d not in ds["status"].dims]
    if extra:
        raise InputError(f"--plot {metric}: {name} is an array per run; plot a number per run")
    data = data.astype(np.float64).where(ds["status"] == 1)
    unit = ds[name].attrs.get("units")
    return data, f"{metric} ({unit})" if unit else metric


def plot_sweep(
    source: Any,
    metric: str,
    *,
    x: str | None = None,
    y: str | None = None,
    out: str | os.PathLike[str] | None = None,
) -> Any:
    """Draws ``metric`` of a sweep (a Dataset of :func:`motes.open_sweep`,
    or its folder) against ``x`` (a line), or ``x`` and ``y`` (a heatmap);
    given neither, against the first two swept keys that are not seeds
    (the first one if there is one). Writes the picture to
    ``out`` (PNG, SVG, PDF) if given; returns the matplotlib Figure."""
    try:
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
    except ImportError:
        raise InputError(
            'plots need matplotlib: pip install "motes[render]" (or matplotlib)'
        ) from None
    if isinstance(source, (str, os.PathLike)):
        from motes.sweeps.store import open_results

        source = open_results(source)
    ds = source
    data, ylabel = _metric(ds, metric)
    along_runs = "run" in ds["status"].dims
    if along_runs:  # the keys are coordinates along `run`, in the order they were given
        order = [str(k) for k in ds.attrs.get("swept", [])]
        keys = [k for k in order if k in ds.coords] or [
            str(k) for k in ds.coords if k not in ("run", "axis")
        ]
    else:
        keys = [str(k) for k in ds["status"].dims]
    for given in (x, y):
        if given is not None and given not in keys:
            raise InputError(f"no swept key {given!r}; the sweep's keys: {', '.join(keys)}")
    seeds = [k for k in keys if _is_seed(k) and k not in (x, y)]
    free = [k for k in keys if k not in seeds]
    picked = x is not None
    x = x or (free[0] if free else keys[0])
    if y is None and not picked:  # two keys to show: a heatmap
        rest = [k for k in free if k != x]
        y = rest[0] if rest and not along_runs else None
    title = str(ds.attrs.get("title", "sweep"))
    fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
    if along_runs:
        xs = np.asarray(ds[x].values, dtype=np.float64)
        keys_left = [k for k in keys if k != x]
        colour = keys_left[0] if keys_left else None
        if colour is not None:
            shown = ax.scatter(xs, data.values, c=np.asarray(ds[colour].values, np.float64))
            fig.colorbar(shown, ax=ax, label=colour)
        else:
            ax.scatter(xs, data.values)
        ax.set_xlabel(x)
        ax.set_ylabel(ylabel)
    else:
        averaged = [k for k in data.dims if k not in (x, y) and k not in seeds]
        if averaged:
            title += f" (mean over {', '.join(map(str, averaged))})"
        # the other keys averaged over first; the seeds' spread is that of these means
        reduced = data.mean(dim=averaged) if averaged else data
        mean = reduced.mean(dim=seeds) if seeds else reduced
        if y is None:
            xs = np.asarray(ds[x].values, dtype=np.float64)
            ax.plot(
                xs,
                mean.values,
                marker="o",
                label=f"mean over {', '.join(seeds)}" if seeds else None,
            )
            if seeds:
                low = reduced.min(dim=seeds).values
                high = reduced.max(dim=seeds).values
                n = int(np.prod([ds.sizes[s] for s in seeds]))
                ax.fill_between(xs, low, high, alpha=0.3, label=f"lowest to highest of {n} seeds")
                ax.legend()
            ax.set_xlabel(x)
            ax.set_ylabel(ylabel)
        else:
            grid = mean.transpose(y, x).values
            image = ax.imshow(grid, origin="lower", aspect="auto")
            ax.set_xticks(range(ds.sizes[x]), [_tick(v) for v in ds[x].values])
            ax.set_yticks(range(ds.sizes[y]), [_tick(v) for v in ds[y].values])
            fig.colorbar(image, ax=ax, label=ylabel + (" (mean over seeds)" if seeds else ""))
            ax.set_xlabel(x)
            ax.set_ylabel(y)
    ax.set_title(textwrap.fill(f"{title}: {metric}", 70), fontsize=10)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=100)
    return fig


def _tick(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v)
