"""Figures people can publish: every figure as PNG plus SVG/PDF on request,
legends that do not cover data, lost points off the data, the ``--format`` option.

Why this file is over 300 lines: the checker of legends over data and of the lost strip is shared by every figure's test.

Synthetic data only (no simulation): each plot function draws in well under a second.
"""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from pen_hand import cli  # noqa: E402
from pen_lab.cli import drop as drop_cli  # noqa: E402
from pen_lab.core.experiments import figures as F  # noqa: E402
from pen_lab.core.experiments import figures_run, figures_sweep  # noqa: E402
from pen_lab.core.experiments.sweep_folder import SweepResult  # noqa: E402
from pen_lab.core.experiments.sweep_spec import SweepSpec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OMEGAS = tuple(float(w) for w in range(1, 61))
LOST = {w for w in OMEGAS if 27 <= w <= 41 or w in (52, 53, 54, 55, 58, 59, 60)}


# ---------------------------------------------------------------- synthetic data


def sweep_result(dense: bool = False) -> SweepResult:
    """A 60-point sweep shaped like the default one; ``dense``: q_max and θ_max jump over the
    whole axis (a legend anywhere inside the axes would cover a point)."""
    rng = np.random.default_rng(1)
    rows = []
    for w in OMEGAS:
        if dense:
            q, th = rng.uniform(0.0, 1.3, 2)
        else:
            q, th = 0.7 + 0.6 * np.exp(-(((w - 15) / 8) ** 2)), 0.75 - 0.004 * w
        lost = w in LOST
        rows.append(
            {
                "omega": w,
                "q_max": float(q),
                "theta_max": float(th),
                "pen_lost": lost,
                "fault": None,
                "omega_r": 16.0 + 10.0 * np.sin(w / 10),
                "period": {"category": "lost" if lost else "period-1", "label": "lost" if lost else "period 1"},
                "poincare_q": [] if lost else [float(-np.sin(w / 8))] * 3,
            }
        )
    return SweepResult(SweepSpec(omegas=OMEGAS, duration=5.0), rows)


def portraits():
    t = np.linspace(0.0, 1.0, 500)
    return [
        {"omega": w, "q": a * np.sin(w * t), "q_rate": a * w * np.cos(w * t), "squareness": 0.8, "lost": w == 20}
        for w, a in ((4.0, 0.7), (12.0, 1.0), (20.0, 1.1))
    ]


def drop_result():
    from pen_lab.core.drop import DropResult
    from pen_sim_node.core import kernel as K

    t = np.linspace(0.0, 1.0, 200)
    rows = np.zeros((t.size, max(K.REC.values()) + 1))
    rows[:, K.REC["t"]] = t
    rows[:, K.REC["pen_x"]] = 0.02 + 0.02 * np.tanh(10 * (t - 0.2))
    rows[:, K.REC["pen_y"]] = -0.035 * np.tanh(8 * t)
    rows[:, K.REC["pen_angle"]] = -0.7 * np.tanh(12 * t)
    rows[:, K.REC["contact_upper_normal_force"]] = np.abs(np.sin(30 * t))
    rows[:, K.REC["contact_lower_normal_force"]] = np.abs(np.cos(30 * t))
    return DropResult(
        gap=0.016,
        offset=0.02,
        duration=1.0,
        t_contact_lower=0.0286,
        t_contact_upper=0.124,
        t_rest=0.34,
        t_free_fall=0.0286,
        final_x=0.04,
        final_y=-0.035,
        final_angle=-0.7,
        lost_reason=None,
        t=t,
        rows=rows,
    )


def _t():
    return np.linspace(0.0, 1.0, 300)


#: every figure of the repository drawn from data: name -> f(path, formats)
PLOTS = {
    "frequency_response": lambda p, f: F.plot_frequency_response(sweep_result(dense=True), p, formats=f),
    "bifurcation": lambda p, f: F.plot_bifurcation(sweep_result(), p, formats=f),
    "phase_portraits": lambda p, f: F.plot_phase_portraits(portraits(), p, "Fig 6.4", formats=f),
    "q_theta": lambda p, f: F.plot_q_theta(
        {"q": np.sin(58 * _t()), "theta": 0.6 * np.sin(58 * _t() + 1)}, p, "Fig 6.6", formats=f
    ),
    "resonance": lambda p, f: F.plot_resonance(
        sweep_result(dense=True), sweep_result().column("omega_r"), (18.3, 22.7), p, formats=f
    ),
    "controller_action": lambda p, f: F.plot_controller_action(
        _t(), 0.01 * np.sin(19 * _t()), 1 + np.sin(19 * _t()), -1 - np.sin(19 * _t()), p, "Fig 5.1", formats=f
    ),
    "estimator_accel": lambda p, f: F.plot_estimator_accel(
        _t(), np.sin(9 * _t()), _t()[::3], np.sin(9 * _t()[::3]), [(0.03, "lower"), (0.12, "upper")], p, formats=f
    ),
    "estimator_position": lambda p, f: F.plot_estimator_position(
        _t(),
        0.02 * _t(),
        -0.03 * _t(),
        _t()[::3],
        0.021 * _t()[::3],
        -0.029 * _t()[::3],
        [(0.03, "lower"), (0.12, "upper")],
        p,
        formats=f,
    ),
    "drop": lambda p, f: drop_cli.plot_drop(drop_result(), p, formats=f),
}
#: the figures whose legends are placed outside the axes (issue 13 item 6); plot_bifurcation and
#: the estimator figures have other owners for now: add them here when their legends move
LEGEND_CHECKED = ("frequency_response", "phase_portraits", "q_theta", "resonance", "controller_action", "drop")


# ---------------------------------------------------------------- files


@pytest.mark.parametrize("name", sorted(PLOTS))
def test_every_figure_writes_png_and_on_request_svg_and_pdf(name, drawing):
    d = drawing(name)
    folder = d["folder"]
    assert (folder / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    root = ET.parse(folder / "fig.svg").getroot()
    assert root.tag.rpartition("}")[2] == "svg"
    assert (folder / "fig.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in folder.iterdir()) == ["fig.pdf", "fig.png", "fig.svg"]
    assert d["open_after"] == [], "the figure was not closed"


@pytest.mark.parametrize("name", ["frequency_response", "drop"])
def test_png_only_by_default(name, tmp_path):
    PLOTS[name](tmp_path / "fig.png", ("png",))
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_save_figure_returns_the_files_and_keeps_the_output_reproducible(tmp_path):
    paths = []
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0], label="x")
        paths.append(F.save_figure(fig, tmp_path / sub / "f.png", "pdf,svg"))
    assert [p.name for p in paths[0]] == ["f.png", "f.pdf", "f.svg"]
    for a, b in zip(*paths):
        assert a.read_bytes() == b.read_bytes(), f"{a.suffix}: same figure, different bytes"


def test_figure_paths():
    assert F.figure_paths("out/fig.png") == [Path("out/fig.png")]
    assert F.figure_paths("out/fig.png", "svg") == [Path("out/fig.png"), Path("out/fig.svg")]
    assert F.figure_paths("out/fig", ["pdf"]) == [Path("out/fig.png"), Path("out/fig.pdf")]
    # a vector suffix counts as asked for; an unknown one is kept in the stem
    assert F.figure_paths("out/fig.pdf") == [Path("out/fig.png"), Path("out/fig.pdf")]
    assert F.figure_paths("out/v1.2") == [Path("out/v1.2.png")]


def test_parse_formats():
    assert F.parse_formats(None) == ("png",)
    assert F.parse_formats("svg") == ("png", "svg")
    assert F.parse_formats(" PDF , .svg,png ") == ("png", "pdf", "svg")
    assert F.parse_formats(["svg", "png,svg", "pdf"]) == ("png", "svg", "pdf")


@pytest.mark.parametrize("bad", ["jpg", "png,eps", "", ","])
def test_a_bad_format_is_refused_naming_it_and_what_is_allowed(bad, tmp_path):
    with pytest.raises(ValueError, match="allowed: png, svg, pdf") as err:
        F.parse_formats(bad)
    assert repr(bad.split(",")[-1].strip()) in str(err.value) or repr(bad) in str(err.value)
    fig, _ = plt.subplots()
    with pytest.raises(ValueError, match="allowed: png, svg, pdf"):
        F.save_figure(fig, tmp_path / "f.png", bad)
    assert list(tmp_path.iterdir()) == [], "wrote a file before refusing"
    assert plt.get_fignums() == []
    with pytest.raises(ValueError, match="figure format 'jpg'"):
        F.plot_frequency_response(sweep_result(), tmp_path / "g.png", formats=("svg", "jpg"))


# ---------------------------------------------------------------- legends and lost points


def _segments_display(line, steps: int = 16) -> np.ndarray:
    """A line's vertices and points along each segment, in display coordinates."""
    xy = np.asarray(line.get_transform().transform(line.get_xydata()), dtype=float)
    xy = xy[np.isfinite(xy).all(axis=1)]
    if len(xy) < 2 or line.get_linestyle() in ("None", "none", ""):
        return xy
    f = np.linspace(0.0, 1.0, steps, endpoint=False)[:, None, None]
    along = xy[:-1][None] + f * (xy[1:] - xy[:-1])[None]
    return np.vstack([along.reshape(-1, 2), xy[-1:]])


def _inside(box, pts) -> np.ndarray:
    """Which display points lie in a Bbox."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    return (pts[:, 0] >= box.x0) & (pts[:, 0] <= box.x1) & (pts[:, 1] >= box.y0) & (pts[:, 1] <= box.y1)


def covered_points(fig) -> list[tuple[str, str]]:
    """(legend's axes label, line label) of every plotted point (and point along a line) that
    lies inside a legend's window extent.  Draws the figure first."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [a.get_legend() for a in fig.axes if a.get_legend() is not None] + list(fig.legends)
    hits = []
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            for line in ax.get_lines():
                pts = _segments_display(line)
                if len(pts) and _inside(box, pts).any():
                    hits.append((leg.axes.get_ylabel() if leg.axes else "figure", line.get_label()))
    return hits


def _spy_on_save_figure(monkeypatch: pytest.MonkeyPatch) -> list:
    """The figures handed to save_figure from now on, inspected before they are written and closed."""
    seen: list = []
    real = F.save_figure

    def spy(fig, path, formats=("png",)):
        seen.append({"hits": covered_points(fig), "fig": fig, **_lost_geometry(fig)})
        return real(fig, path, formats)

    for module in (F, figures_sweep, figures_run):  # the modules whose figures call it by that name
        monkeypatch.setattr(module, "save_figure", spy)
    return seen


@pytest.fixture
def drawn(monkeypatch):
    """The figures handed to save_figure during the test, inspected before they are written and closed."""
    return _spy_on_save_figure(monkeypatch)


@pytest.fixture(scope="module")
def drawing(tmp_path_factory):
    """``drawing(name)``: PLOTS[name] drawn once for this module's tests (a PDF's font subsetting alone
    takes about 0.5 s), written as PNG, SVG and PDF: its folder, the figures save_figure was handed
    (``seen``, as :func:`drawn`'s) and the figures still open after it (``open_after``).  The spy draws
    each canvas once before it is written (the legend check needs the layout); the product writes an
    undrawn one, as :func:`test_png_only_by_default` and the figure commands' own tests do."""
    done: dict[str, dict] = {}

    def draw(name: str) -> dict:
        if name not in done:
            folder = tmp_path_factory.mktemp(name)
            with pytest.MonkeyPatch.context() as mp:
                seen = _spy_on_save_figure(mp)
                PLOTS[name](folder / "fig.png", ("svg", "pdf"))
            done[name] = {"folder": folder, "seen": seen, "open_after": plt.get_fignums()}
        return done[name]

    return draw


def _lost_geometry(fig) -> dict:
    """Where the 'pen lost' strip's markers are against every other axes of the figure."""
    strips = [a for a in fig.axes if a.get_ylabel() == "pen lost"]
    if not strips:
        return {"strip": None}
    strip = strips[0]
    marks = np.vstack([ln.get_transform().transform(ln.get_xydata()) for ln in strip.get_lines()])
    others = [a for a in fig.axes if a is not strip and a.bbox.bounds != strip.bbox.bounds]
    inside = [a.get_ylabel() for a in others if _inside(a.bbox, marks).any()]
    return {"strip": strip, "marks": marks, "marks_inside": inside}


def test_the_overlap_check_finds_a_legend_on_dense_data():
    """The checker itself: a legend inside the axes on data that fill them is caught."""
    fig, ax = plt.subplots()
    rng = np.random.default_rng(0)
    ax.plot(rng.uniform(0, 1, 400), rng.uniform(0, 1, 400), ".", label="dense")
    ax.legend(loc="best")
    assert covered_points(fig)
    plt.close(fig)


@pytest.mark.parametrize("name", LEGEND_CHECKED)
def test_legends_cover_no_data(name, drawing):
    seen = drawing(name)["seen"]
    assert seen, "the figure did not go through save_figure"
    for d in seen:
        assert any(a.get_legend() is not None for a in d["fig"].axes), "no legend at all"
        assert d["hits"] == [], f"legend covers data: {d['hits']}"


@pytest.mark.parametrize("name", ["frequency_response", "resonance"])
def test_lost_points_sit_in_their_own_strip_below_the_data(name, drawing):
    (d,) = drawing(name)["seen"]
    assert d["strip"] is not None, "no 'pen lost' strip"
    assert len(d["marks"]) == len(LOST)
    assert d["marks_inside"] == [], "a lost point is drawn inside the data axes"
    main = d["fig"].axes[0]
    assert (d["marks"][:, 1] < main.bbox.y0).all(), "the strip is not below the axes"
    lost_x = sorted(d["strip"].get_lines()[0].get_xdata())
    assert lost_x == sorted(LOST)
    # no cross left at y = 0 among the data
    for line in main.get_lines():
        assert line.get_marker() != "x"


def test_no_strip_when_nothing_is_lost(tmp_path, drawn):
    res = sweep_result()
    for r in res.rows:
        r["pen_lost"] = False
    F.plot_frequency_response(res, tmp_path / "fig.png")
    (d,) = drawn
    assert d["strip"] is None
    assert d["fig"].axes[0].get_xlabel(), "the x label went missing"


def test_reference_lines_are_labelled(drawing):
    """The study's bands and 19 rad/s (Fig 6.3), eq 6.6's band (resonance) and the squareness
    threshold (Figs 6.4-6.5) are named in the legends."""
    texts = []
    for d in [d for name in ("frequency_response", "resonance", "phase_portraits") for d in drawing(name)["seen"]]:
        for a in d["fig"].axes:
            leg = a.get_legend()
            if leg is not None:
                texts.append(" ".join([t.get_text() for t in leg.get_texts()] + [leg.get_title().get_text()]))
    fr, res, port = texts
    for want in ("4-25 rad/s", "> 25 rad/s", "45-58 rad/s", "19 rad/s"):
        assert want in fr, want
    assert "eq 6.6 band 18.3-22.7" in res
    assert "0.85" in port


# ---------------------------------------------------------------- the --format option


@pytest.mark.parametrize("command", ["sweep", "portraits", "report", "drop"])
def test_format_option_on_every_figure_command(command):
    parser = cli.build_parser()
    assert parser.parse_args([command]).formats == ("png",)
    args = parser.parse_args([command, "--format", "svg,PDF", "--format", "png", "--format", "svg"])
    assert args.formats == ("png", "svg", "pdf")


@pytest.mark.parametrize("command", ["sweep", "portraits", "report", "drop"])
def test_a_bad_format_on_the_command_line_exits_2(command, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([command, "--format", "png,jpg"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "--format" in err and "'jpg'" in err and "png, svg, pdf" in err


@pytest.mark.parametrize("script", ["delay_study.py", "loop_analysis.py"])
def test_the_figure_scripts_take_format(script):
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), "--format", "gif"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert "'gif'" in done.stderr and "png, svg, pdf" in done.stderr
    shown = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / script), "--help"], capture_output=True, text=True, timeout=120
    )
    assert "--format" in shown.stdout


def test_a_figure_saved_again_in_fewer_formats_leaves_no_stale_copy(tmp_path):
    """A report or portraits rerun without --format svg kept the earlier run's .svg of other data (a review)."""
    from pen_lab.core.experiments.figure_files import save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    save_figure(fig, tmp_path / "f.png", formats=("png", "svg", "pdf"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.pdf", "f.png", "f.svg"]
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    save_figure(fig, tmp_path / "f.png", formats=("png",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
