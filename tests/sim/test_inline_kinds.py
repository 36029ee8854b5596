"""A scenario's own object kinds (``[[kinds]]``): loading, every rule's error, physics, pictures."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from sim.errors import ObjectKindError, ScenarioError
from sim.objects import CATALOGUE, G, ObjectKind
from sim.robot import DRIVE_FORCE
from sim.scenario import SCENARIO_NAMES, builtin_path, load_scenario, scenario_from_dict
from sim.sensors import MotorCommand
from sim.world import World

HEAD = """
[room]
width = 6.0
height = 4.0

[robot]
x = 1.0
y = 2.0
theta = 0.0
"""

# A wedge of 0.4 x 0.3 m with a cut corner (five vertices), not in the catalogue.
WEDGE = [[0.0, 0.0], [0.4, 0.0], [0.4, 0.1], [0.2, 0.3], [0.0, 0.3]]


def kind_table(**fields: object) -> str:
    values = {"name": "wedge", "mass": 3.0, "floor_mu": 0.4, "polygons": [WEDGE], **fields}
    return "[[kinds]]\n" + "".join(
        f"{k} = {_toml(v)}\n" for k, v in values.items() if v is not None
    )


def _toml(value: object) -> str:
    if isinstance(value, str) and (value in ("nan", "inf") or value.startswith("[")):
        return value  # written as TOML already (its own nan and inf)
    if isinstance(value, str):
        return f'"{value}"'
    return repr(value).replace("(", "[").replace(")", "]")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "mine.toml"
    top = not text.startswith("[")  # a top-level key goes before the first table
    path.write_text(text + HEAD if top else HEAD + text, encoding="utf-8")
    return path


def dict_scenario(kind: dict, x: float = 2.0, theta: float = 0.0):
    data = {
        "room": {"width": 6.0, "height": 4.0},
        "robot": {"x": 1.0, "y": 2.0, "theta": 0.0},
        "kinds": [kind],
        "objects": [{"name": "it", "kind": kind["name"], "x": x, "y": 2.0, "theta": theta}],
    }
    return scenario_from_dict(data, "test")


def test_the_example_scenario_loads_with_its_own_kind_beside_the_catalogue() -> None:
    scenario = load_scenario(builtin_path("custom-kind"))
    cart = scenario.kind("hand-cart")
    assert scenario.own_kinds == (cart,)
    assert set(scenario.kinds) == set(CATALOGUE) | {"hand-cart"}
    assert scenario.kind("crate") is CATALOGUE["crate"]
    assert scenario.object("cart").kind == "hand-cart"
    assert len(cart.polygons) == 2 and len(cart.circles) == 1 and cart.pushable
    assert cart.mass == 12.0 and cart.floor_mu == 0.15
    assert cart.description.startswith("an L-shaped hand cart")
    # Shifted to its centroid, as the catalogue's kinds are: the pose is the centroid's.
    gx = sum(
        a * x
        for a, x in zip(
            cart.areas,
            [sum(p[0] for p in q) / 4 for q in cart.polygons] + [cart.circles[0][0]],
            strict=True,
        )
    )
    assert gx / cart.area == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(
        ScenarioError, match=re.escape(f"{scenario.source}: unknown kind 'cartt'; known kinds: ")
    ):
        scenario.kind("cartt")
    assert "hand-cart" not in CATALOGUE  # a scenario's kind stays the scenario's
    assert "custom-kind" in SCENARIO_NAMES
    assert load_scenario("custom-kind").kind("hand-cart") == cart


def test_an_unknown_kind_lists_the_files_own_kinds_too(tmp_path: Path) -> None:
    path = write(tmp_path, kind_table() + '[[objects]]\nkind = "wedgee"\nx = 3.0\ny = 2.0\n')
    known = ", ".join(sorted([*CATALOGUE, "wedge"]))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert (
        str(caught.value) == f"{path}: objects[0].kind: unknown kind 'wedgee'; known kinds: {known}"
    )


def test_an_objects_overlap_is_checked_with_its_own_outline(tmp_path: Path) -> None:
    # A 1 m plank reaches 0.5 m either side of its centroid: at x = 5.6 it is in the wall,
    # and the error names it by its own kind.
    table = kind_table(name="plank", polygons=[[[0.0, 0.0], [1.0, 0.0], [1.0, 0.1], [0.0, 0.1]]])
    path = write(tmp_path, table + '[[objects]]\nkind = "plank"\nx = 5.6\ny = 2.0\n')
    with pytest.raises(
        ScenarioError, match=r"objects\[0\]: 'plank' \(plank\) at \(5.6, 2\) overlaps a wall"
    ):
        load_scenario(path)


BAD = [
    (
        "non-convex",
        kind_table(polygons=[[[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]]]),
        "kinds[0].polygons[0]: is not convex: it turns the wrong way at vertex 3, (1.0, 1.0); "
        "split it into convex polygons, counter-clockwise (an L is two boxes)",
    ),
    (
        "clockwise",
        kind_table(polygons=[[[0, 0], [0, 0.3], [0.3, 0.3], [0.3, 0]]]),
        "kinds[0].polygons[0]: is clockwise: list its vertices counter-clockwise (the same "
        "vertices in reverse order), actual value: "
        "((0.0, 0.0), (0.0, 0.3), (0.3, 0.3), (0.3, 0.0))",
    ),
    (
        "star",
        kind_table(polygons=[[[1, 0], [-0.8, 0.6], [0.3, -0.95], [0.3, 0.95], [-0.8, -0.6]]]),
        "kinds[0].polygons[0]: winds round 2 times (a star): a convex polygon winds round once, "
        "actual value: ((1.0, 0.0), (-0.8, 0.6), (0.3, -0.95), (0.3, 0.95), (-0.8, -0.6))",
    ),
    (
        "collinear",
        kind_table(polygons=[[[0, 0], [0.2, 0], [0.4, 0], [0.4, 0.3], [0, 0.3]]]),
        "kinds[0].polygons[0]: has three vertices in a line at vertex 1, (0.2, 0.0): drop it "
        "(a convex polygon turns at every vertex)",
    ),
    (
        "two vertices",
        kind_table(polygons=[[[0, 0], [0.2, 0]]]),
        "kinds[0].polygons[0]: must have at least 3 vertices, "
        "actual value: ((0.0, 0.0), (0.2, 0.0))",
    ),
    (
        "a repeated vertex",
        kind_table(polygons=[[[0, 0], [0.3, 0], [0.3, 0], [0, 0.3]]]),
        "kinds[0].polygons[0]: repeats vertex 1 at vertex 2, (0.3, 0.0)",
    ),
    ("zero mass", kind_table(mass=0), "kinds[0].mass: must be positive, actual value: 0.0"),
    ("negative mass", kind_table(mass=-2.0), "kinds[0].mass: must be positive, actual value: -2.0"),
    (
        "no friction",
        kind_table(floor_mu=0.0),
        "kinds[0].floor_mu: must be positive, actual value: 0.0",
    ),
    ("NaN mass", kind_table(mass="nan"), "kinds[0].mass: must be finite, actual value: nan"),
    (
        "inf friction",
        kind_table(floor_mu="inf"),
        "kinds[0].floor_mu: must be finite, actual value: inf",
    ),
    (
        "NaN vertex",
        kind_table(polygons="[[[0, 0], [0.3, nan], [0, 0.3]]]"),
        "kinds[0].polygons[0][1]: must be [x, y], 2 finite numbers, actual value: [0.3, nan]",
    ),
    (
        "a vertex of three numbers",
        kind_table(polygons=[[[0, 0], [0.3, 0, 1], [0, 0.3]]]),
        "kinds[0].polygons[0][1]: must be [x, y], 2 finite numbers, actual value: [0.3, 0, 1]",
    ),
    (
        "a string vertex",
        kind_table(polygons=[[[0, 0], "corner", [0, 0.3]]]),
        "kinds[0].polygons[0][1]: must be [x, y], 2 finite numbers, actual value: 'corner'",
    ),
    (
        "polygons not an array",
        kind_table(polygons="box"),
        "kinds[0].polygons: must be an array of polygons, actual value: 'box'",
    ),
    (
        "a zero radius",
        kind_table(polygons=None, circles=[[0, 0, 0]]),
        "kinds[0].circles[0]: radius must be positive, actual value: 0.0",
    ),
    (
        "a circle of two numbers",
        kind_table(polygons=None, circles=[[0, 0.1]]),
        "kinds[0].circles[0]: must be [cx, cy, r], 3 finite numbers, actual value: [0, 0.1]",
    ),
    (
        "no parts",
        kind_table(polygons=None),
        "kinds[0]: a kind needs at least one polygon or circle",
    ),
    ("missing mass", kind_table(mass=None), "kinds[0].mass: is required"),
    ("missing name", kind_table(name=None), "kinds[0].name: is required"),
    ("missing floor_mu", kind_table(floor_mu=None), "kinds[0].floor_mu: is required"),
    (
        "unknown key",
        kind_table(colour="red"),
        "kinds[0].colour: unknown key 'colour'; allowed keys: name, description, mass, "
        "floor_mu, polygons, circles",
    ),
    (
        "duplicate name",
        kind_table() + kind_table(),
        "kinds[1].name: duplicate kind name 'wedge'",
    ),
    (
        "a catalogue name",
        kind_table(name="crate"),
        "kinds[0].name: 'crate' is a catalogue kind: a scenario's kind needs a name of its own",
    ),
    (
        "a description not a string",
        kind_table(description=3),
        "kinds[0].description: must be a string, actual value: 3",
    ),
    (
        "kinds not an array",
        'kinds = "wedge"\n',
        "kinds: must be an array of tables, actual value: 'wedge'",
    ),
]


@pytest.mark.parametrize(("text", "message"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_each_bad_kind_is_one_scenario_error_naming_the_key(
    tmp_path: Path, text: str, message: str
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value) == f"{path}: {message}"


def test_the_catalogue_and_a_python_kind_break_the_same_rules_with_the_same_error() -> None:
    with pytest.raises(ObjectKindError) as caught:
        ObjectKind("wedge", "", 3.0, 0.4, polygons=(((0, 0), (0, 0.3), (0.3, 0.3), (0.3, 0)),))
    assert caught.value.field == "polygons[0]"
    assert str(caught.value).startswith("wedge: polygons[0] is clockwise: list its vertices")
    assert isinstance(caught.value, ValueError)
    with pytest.raises(ObjectKindError, match=r"^tube: circles\[0\] radius must be positive"):
        ObjectKind("tube", "", 1.0, 0.4, circles=((0.0, 0.0, -0.1),))
    with pytest.raises(
        ObjectKindError, match=r"^bin: mass must be a finite number, actual value: nan$"
    ):
        ObjectKind("bin", "", math.nan, 0.4, circles=((0.0, 0.0, 0.1),))


def test_a_light_kind_of_the_files_own_is_pushed_and_a_heavy_one_is_not() -> None:
    light = {"name": "wedge", "mass": 3.0, "floor_mu": 0.4, "polygons": [WEDGE]}
    heavy = {**light, "name": "anvil", "mass": 60.0, "floor_mu": 0.5}
    assert 3.0 * 0.4 * G < DRIVE_FORCE < 60.0 * 0.5 * G
    moved = {}
    for spec in (light, heavy):
        world = World(dict_scenario(spec, x=2.0, theta=math.pi / 2), seed=0)
        start = world.truth().objects["it"].pose
        for _ in range(80):  # 8 s at 0.2 m/s: contact after ~3.3 s
            world.step(MotorCommand(0.2, 0.0))
        end = world.truth().objects["it"].pose
        moved[spec["name"]] = math.hypot(end.x - start.x, end.y - start.y)
        robot = world.truth().robot
        if spec is heavy:  # the robot stalls at the face it drove into
            assert robot.x < start.x - 0.1
    assert moved["wedge"] > 0.5
    assert moved["anvil"] < 0.005


def test_the_laser_sees_the_kinds_own_outline() -> None:
    # A wide plank broadside at x = 3 m: the beam straight ahead hits its near face, 0.05 m
    # before its centroid, and the kind's truth names it.
    plank = {"name": "plank", "mass": 3.0, "floor_mu": 0.4}
    plank["polygons"] = [[[0.0, 0.0], [0.1, 0.0], [0.1, 0.8], [0.0, 0.8]]]
    world = World(dict_scenario(plank, x=3.0), seed=0)
    frame = world.frame
    ahead = int(abs(frame.scan.bearings()).argmin())
    assert world.truth().beam_object[ahead] == "it"
    assert frame.scan.ranges[ahead] == pytest.approx(3.0 - 0.05 - 1.0, abs=0.05)
    assert world.truth().objects["it"].radius == pytest.approx(math.hypot(0.05, 0.4))


def test_the_world_picture_draws_the_kinds_own_outline(tmp_path: Path) -> None:
    from ontogeny.pictures.world import save_world

    scenario = load_scenario("custom-kind")
    world = World(scenario, seed=0)
    for _ in range(31):  # the cart is wheeled in at 3 s
        world.step(MotorCommand())
    truth = world.truth()
    assert truth.objects["cart"].present
    path = save_world(tmp_path / "cart.png", truth, scenario, world.frame.scan)
    assert path.stat().st_size > 1000
    assert truth.objects["cart"].pose == pytest.approx(scenario.object("cart").pose, abs=1e-6)


def test_the_formats_example_in_the_docstring_loads() -> None:
    import textwrap
    import tomllib

    import sim.scenario

    doc = sim.scenario.__doc__ or ""
    block = doc.split("::\n", 1)[1].split("\nA kind's polygons")[0]
    data = tomllib.loads(textwrap.dedent(block))
    scenario = scenario_from_dict(data, "docstring")
    cart = scenario.kind("cart")
    assert cart.mass == 8.0 and len(cart.polygons) == 1 and len(cart.circles) == 1
    assert scenario.object("bin").kind == "recycle-bin"
