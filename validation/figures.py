"""SI figures reproduced: every figure panel and movie of the SI from the presets, into one
folder with an index page (index.md) showing each beside the scenario that made it.

    python validation/figures.py --outdir out/figures [--quick] [--no-movies]

Checks: every preset runs, and every figure file is written and not blank. ``--quick``
shortens each run (a tenth of its time span) and skips the movies.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from _common import Check, parser, report

from tropism import load_scenario, preset_names, scenario_to_toml, simulate
from tropism.plot import _mpl, _project, fig_metrics, fig_shapes, scene_axes


def _run(name: str, quick: bool):
    sc = load_scenario(name)
    if quick:
        sc = load_scenario(name, {"time.end": sc.time.end / 10})
    return simulate(sc, progress=False)


def _tip_patterns(results, title):
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(6, 6))
    for label, res in results:
        h1, h2, up, lab = scene_axes(res.scenario.mechanics.gravity)
        q = _project(res.tip, (h1, h2, up))
        ax.plot(q[:, 0], q[:, 1], lw=1, label=label)
    ax.plot(0, 0, "k+", ms=10)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(lab[0])
    ax.set_ylabel(lab[1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def _overlay_metrics(results, title):
    plt = _mpl()
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.6))
    for label, res in results:
        for ax, key in zip(axs, ("alignment", "curvature", "torsion"), strict=True):
            ax.plot(res.t, res.metrics[key], label=label)
            ax.set_title(key)
            ax.set_xlabel("t")
    axs[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _tip_angle(results, title):
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, res in results:
        d3 = res.R[:, -1, :, 2]
        ang = np.degrees(np.arctan2(d3[:, 1], d3[:, 0]))
        ax.plot(res.t, ang, label=label)
    ax.set_xlabel("t [h]")
    ax.set_ylabel("tip angle from the horizontal [deg]")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return fig


# panel -> (title, presets, kind)
PANELS = [
    ("fig4", "Fig. 4: gravitropism with a rotating base (movies S1-S4)",
     [n for n in preset_names() if n.startswith("fig4-")], "metrics"),
    ("fig5", "Fig. 5: phototropism towards a fixed light",
     [n for n in preset_names() if n.startswith("fig5-")], "shapes"),
    ("fig6", "Fig. 6: day-night cycle (movies S5, S6)",
     [n for n in preset_names() if n.startswith("fig6-")], "shapes"),
    ("fig7", "Fig. 7A-C: photogravitropism of a heavy growing stem",
     [n for n in preset_names() if n.startswith("fig7-")], "shapes"),
    ("fig7de", "Fig. 7D-E: escape from the shade around a canopy corner",
     ["fig7de-canopy-escape"], "shapes"),
    ("fig8a", "Fig. 8A: circumnutation", ["fig8a-nutation"], "patterns"),
    ("fig8b", "Fig. 8B: circumnutation, turnover Q = 1..10",
     sorted((n for n in preset_names() if n.startswith("fig8b-")),
            key=lambda n: int(n.rsplit("Q", 1)[1])), "patterns"),
    ("fig8c", "Fig. 8C: circumnutation, alpha = 0..1.5",
     sorted((n for n in preset_names() if n.startswith("fig8c-")),
            key=lambda n: float(n.rsplit("alpha", 1)[1])), "patterns"),
    ("fig8def", "Fig. 8D-F: thigmotropic wrapping (movies S7-S9)",
     [n for n in preset_names() if n.startswith(("fig8d-", "fig8e-", "fig8f-"))], "shapes"),
    ("fig9a", "Fig. 9A: cucumber hypocotyl, control and touch",
     [n for n in preset_names() if n.startswith("fig9a-")], "angle"),
    ("fig9b", "Fig. 9B: sunflower tip patterns",
     [n for n in preset_names() if n.startswith("fig9b-")], "patterns"),
    ("fig9c", "Fig. 9C: tilted poplar stems, isotropic and anisotropic light",
     [n for n in preset_names() if n.startswith("fig9c-")], "shapes"),
    ("pole", "Pole dance: nutation finds a pole, thigmotropism wraps (SI Sec. 8G)",
     ["pole-dance"], "shapes"),
]

MOVIES = {
    "S1": "fig4-s1-C0.1", "S2": "fig4-s2-C1", "S3": "fig4-s3-C10", "S4": "fig4-s4-C50",
    "S5": "fig6-s5-day-night", "S6": "fig6-s6-day-night-autotropism",
    "S7": "fig8d-s7-thigmotropism", "S8": "fig8e-s8-thigmotropism",
    "S9": "fig8f-s9-thigmotropism", "pole-dance": "pole-dance",
}


def _ink(path: Path) -> float:
    import matplotlib.image as mpimg

    img = mpimg.imread(path)[..., :3]
    return float(np.mean(img.min(axis=-1) < 0.95))


def main(argv=None) -> int:
    p = parser(__doc__)
    p.add_argument("--no-movies", action="store_true")
    args = p.parse_args(argv)
    out = args.outdir or Path("out/figures")
    out.mkdir(parents=True, exist_ok=True)
    plt = _mpl()
    checks: list[Check] = []
    index = ["# SI figures reproduced", "",
             "Each panel from the presets (`tropism show NAME` prints a scenario). "
             + ("Quick mode: a tenth of each run's time span, no movies." if args.quick else ""),
             ""]
    cache = {}
    for key, title, names, kind in PANELS:
        t0 = time.perf_counter()
        results = []
        for n in names:
            try:
                cache[n] = cache.get(n) or _run(n, args.quick)
                results.append((n, cache[n]))
            except Exception as err:  # a preset that fails is a failed check, not a crash
                checks.append(Check(f"{n} runs", 1.0, 0.0, f"{type(err).__name__}: {err}"))
        files = []
        if kind == "metrics":
            files.append((_overlay_metrics(results, title), f"{key}_metrics.png"))
            for n, r in results:
                files.append((fig_shapes(r), f"{key}_{n}_shapes.png"))
        elif kind == "shapes":
            for n, r in results:
                files.append((fig_shapes(r), f"{key}_{n}_shapes.png"))
                files.append((fig_metrics(r), f"{key}_{n}_metrics.png"))
        elif kind == "patterns":
            files.append((_tip_patterns(results, title), f"{key}_patterns.png"))
        elif kind == "angle":
            files.append((_tip_angle(results, title), f"{key}_tip_angle.png"))
        index += [f"## {title}", ""]
        for fig, fname in files:
            fig.savefig(out / fname, dpi=100)
            plt.close(fig)
            ink = _ink(out / fname)
            # blank (white) figure: ink fraction 0; a drawn one has > 0.5 % ink
            checks.append(Check(f"{fname}: missing ink", max(0.0, 0.005 - ink), 0.0,
                                f"ink fraction {ink:.3f}"))
            index.append(f"![{fname}]({fname})")
        index += ["", "<details><summary>scenarios</summary>", ""]
        for n, r in results:
            index += [f"**{n}**", "", "```toml", scenario_to_toml(r.scenario).strip(), "```",
                      ""]
        index += ["</details>", "", f"_{time.perf_counter() - t0:.1f} s_", ""]
    if not (args.quick or args.no_movies):
        from tropism.render import render_movie

        index += ["## Movies", ""]
        for movie, n in MOVIES.items():
            res = cache.get(n) or _run(n, False)
            path = render_movie(res, out / f"movie_{movie}_{n}.gif", size=(480, 360),
                                max_frames=120)
            size = path.stat().st_size
            checks.append(Check(f"movie {movie}: missing bytes (< 10 kB)",
                                max(0.0, 1e4 - size), 0.0, f"{size} bytes"))
            index.append(f"**{movie}** ({n}): ![{movie}]({path.name})")
        index.append("")
    (out / "index.md").write_text("\n".join(index))
    return report("SI figures", checks, args.outdir)


if __name__ == "__main__":
    sys.exit(main())
