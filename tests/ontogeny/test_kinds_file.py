"""Classification on the researcher's own kinds: kinds from a file, the symmetry from the outline,
a malformed kind refused with one clear error."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ontogeny.cli import main
from ontogeny.experiments.kinds_file import kind_table, load_kinds, symmetry_order
from ontogeny.experiments.occasions import occasion_scenario
from sim.errors import ScenarioError
from sim.objects import CATALOGUE, ObjectKind
from sim.scenario import builtin_path

PENTAGON = [
    [round(0.2 * math.cos(2 * math.pi * k / 5), 6), round(0.2 * math.sin(2 * math.pi * k / 5), 6)]
    for k in range(5)
]


def _kinds_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(body, encoding="utf-8")
    return path


def test_symmetry_order_from_the_outline() -> None:
    expected = {
        "box-small": 4, "crate": 4, "recycle-bin": 2, "box-long": 2, "triangle": 3,
        "hexagon": 6, "l-shape": 1, "chair": 4, "cylinder": 0, "tube": 0,
    }  # fmt: skip
    assert {k: symmetry_order(CATALOGUE[k]) for k in expected} == expected

    pentagon = ObjectKind("pentagon", "", 1.0, 0.4, polygons=(tuple(polygon_points(5)),))
    assert symmetry_order(pentagon) == 5
    many = ObjectKind("dodecagon", "", 1.0, 0.4, polygons=(tuple(polygon_points(12)),))
    assert symmetry_order(many) == 12
    # Two circles off the centroid (a peanut) turn onto themselves by half a turn only.
    peanut = ObjectKind("peanut", "", 1.0, 0.4, circles=((0.0, 0.0, 0.1), (0.2, 0.0, 0.1)))
    assert symmetry_order(peanut) == 2


def polygon_points(n: int) -> list[tuple[float, float]]:
    step = 2 * math.pi / n
    return [(0.2 * math.cos(step * k), 0.2 * math.sin(step * k)) for k in range(n)]


def test_kinds_from_a_scenario_and_from_a_kinds_file(tmp_path: Path) -> None:
    (cart,) = load_kinds(builtin_path("custom-kind"))
    assert cart.name == "hand-cart"
    path = _kinds_file(
        tmp_path,
        f'[[kinds]]\nname = "pentagon"\nmass = 3.0\nfloor_mu = 0.4\npolygons = [{PENTAGON}]\n',
    )
    (pentagon,) = load_kinds(path)
    assert pentagon.name == "pentagon" and len(pentagon.polygons[0]) == 5
    # The occasion's room holds the file's kind, as the catalogue's would be held.
    scenario, _truth = occasion_scenario("pentagon", 3, pentagon)
    held = np.array(scenario.kind("pentagon").polygons[0])
    assert np.allclose(held, np.array(pentagon.polygons[0]), atol=1e-12)
    assert kind_table(pentagon)["name"] == "pentagon"


@pytest.mark.parametrize(
    ("body", "says"),
    [
        (
            '[[kinds]]\nname = "w"\nmass = 3.0\nfloor_mu = 0.4\n'
            "polygons = [[[0.0, 0.0], [0.0, 0.4], [0.4, 0.4], [0.4, 0.0]]]\n",
            "kinds[0].polygons[0]: is clockwise",
        ),
        ('[[kinds]]\nname = "w"\nmass = -1.0\nfloor_mu = 0.4\ncircles = [[0, 0, 0.1]]\n', "mass"),
        ('[[kinds]]\nname = "crate"\nmass = 1.0\nfloor_mu = 0.4\n', "is a catalogue kind"),
        ('description = "nothing"\n', "defines no [[kinds]]"),
        ("[room]\nwidth = 3.0\nheight = 3.0\n", "a kinds file holds only"),
    ],
)
def test_a_malformed_kind_is_one_clear_error_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, says: str
) -> None:
    path = _kinds_file(tmp_path, body)
    with pytest.raises(ScenarioError, match="mine.toml"):
        load_kinds(path, scenario=False)
    code = main(["eval", "classify", "--kinds-file", str(path), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert says in err and "Traceback" not in err
    assert len([line for line in err.splitlines() if line.strip()]) == 1


def test_the_experiment_finds_the_files_kinds_by_name() -> None:
    from ontogeny.experiments.classify import ClassifyConfig

    plank = ObjectKind(
        "plank", "", 3.0, 0.4, polygons=(((0, 0), (0.8, 0), (0.8, 0.08), (0, 0.08)),)
    )
    config = ClassifyConfig(kinds=("plank", "crate"), own_kinds=(plank,))
    assert config.spec("plank") is plank
    assert config.spec("crate") is CATALOGUE["crate"]
    assert symmetry_order(config.spec("plank")) == 2


def test_figure_4_draws_a_file_kinds_outline_under_the_figures_own_title(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ontogeny.pictures import shapes as pictures

    drawn = {}

    def keep(fig, path):
        drawn["fig"] = fig
        return path

    monkeypatch.setattr(pictures, "_save", keep)
    pentagon = ObjectKind(
        "pentagon", "five sides", 3.0, 0.4, polygons=(tuple(map(tuple, PENTAGON)),)
    )
    pictures.save_shapes(
        {"pentagon": [None]}, tmp_path / "f.png", None, specs={"pentagon": pentagon}
    )
    fig = drawn["fig"]
    (ax,) = fig.axes
    outlines = [p for p in ax.patches if len(p.get_xy()) == 6]  # five vertices, closed
    assert len(outlines) == 1
    assert fig._suptitle.get_text().startswith("Learned shape models")
