"""sweep and plot_rd (matplotlib's Agg backend)."""

import pytest

import dynmesh

from conftest import wave_grid

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


def test_sweep_and_plot_rd(tmp_path):
    positions, faces = wave_grid(n=8, frames=6)
    results = dynmesh.sweep(positions, faces, bits=range(6, 10), predictors=["auto", "mvavg"])
    assert len(results) == 8
    assert [(r["predictor"], r["bits"]) for r in results[:2]] == [("auto", 6), ("auto", 7)]
    for name in ("auto", "mvavg"):
        curve = [r for r in results if r["predictor"] == name]
        # more bits: less error, more bytes (overall; tiny meshes wobble step to step)
        assert curve[0]["bytes"] < curve[-1]["bytes"]
        assert [r["kg"] for r in curve] == sorted((r["kg"] for r in curve), reverse=True)
    ax = dynmesh.plot_rd(results)
    assert [line.get_label() for line in ax.get_lines()] == ["auto", "mvavg"]
    assert len(ax.get_lines()[0].get_xdata()) == 4
    assert "KG" in ax.get_xlabel() and "bits" in ax.get_ylabel()
    out = tmp_path / "rd.png"
    ax.figure.savefig(out)
    assert out.stat().st_size > 1000


def test_plot_rd_on_given_axes_and_keys():
    import matplotlib.pyplot as plt

    positions, faces = wave_grid(n=6, frames=4)
    results = [dynmesh.evaluate(positions, faces, bits=b) for b in (6, 8)]
    fig, ax = plt.subplots()
    assert dynmesh.plot_rd(results, ax=ax, x="max_error", y="bpvf_geometry") is ax
    assert [line.get_label() for line in ax.get_lines()] == ["dynmesh"]
    with pytest.raises(KeyError, match="nope"):
        dynmesh.plot_rd(results, ax=ax, x="nope")
    with pytest.raises(ValueError):
        dynmesh.plot_rd([])
    with pytest.raises(TypeError):
        dynmesh.sweep(positions, faces, predictors="auto")
    plt.close(fig)
