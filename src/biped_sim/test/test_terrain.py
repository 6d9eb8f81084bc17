"""Terrain YAML validation, random stairs bounds, and the boxes in the compiled model."""

import mujoco
import numpy as np
import pytest
from biped_sim.terrain import (
    PAPER_MAX_HEIGHT,
    PAPER_MAX_RISE,
    PAPER_MIN_HEIGHT,
    RANDOM_MAX_LENGTH,
    RANDOM_MIN_LENGTH,
    load_terrain,
    paper_stairs,
    random_stairs,
    terrain_from_dict,
)

from biped_sim import robot_model


def stairs(*steps, **extra):
    return {"type": "stairs", "stairs": {"start_x": 0.5, "steps": [dict(s) for s in steps], **extra}}


def test_flat_variants():
    for d in (None, {}, {"type": "flat"}):
        assert terrain_from_dict(d).is_flat
    assert load_terrain("").is_flat


@pytest.mark.parametrize(
    ("doc", "field", "range_text"),
    [
        (stairs({"length": -0.1, "height": 0.05}), "stairs.steps[0].length", "(0.0, 5.0]"),
        (
            stairs({"length": 0.3, "height": 0.05}, {"length": 0.3, "height": 0.25}),
            "stairs.steps[1].height",
            "[0.0, 0.2]",
        ),
        (stairs({"length": 0.3, "height": -0.01}), "stairs.steps[0].height", "[0.0, 0.2]"),
        (stairs({"length": 0.3, "height": 0.05}, width=0.0), "stairs.width", "(0.0, 100.0]"),
    ],
)
def test_bad_values_name_field_and_range(doc, field, range_text):
    with pytest.raises(ValueError) as e:
        terrain_from_dict(doc)
    assert field in str(e.value) and range_text in str(e.value)


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        ({"type": "stairs", "stairz": {}}, "<top>"),
        (stairs({"length": 0.3, "height": 0.05}, colour="red"), "stairs"),
        (stairs({"length": 0.3, "height": 0.05, "depth": 1}), "stairs.steps[0]"),
    ],
)
def test_unknown_keys_refused(doc, field):
    with pytest.raises(ValueError, match="unknown key") as e:
        terrain_from_dict(doc)
    assert repr(field) in str(e.value)


def test_other_bad_documents():
    with pytest.raises(ValueError, match="'type'"):
        terrain_from_dict({"type": "hills"})
    with pytest.raises(ValueError, match="stairs.steps"):
        terrain_from_dict({"type": "stairs", "stairs": {"steps": []}})
    with pytest.raises(ValueError, match=r"stairs.steps\[0\].height' is required"):
        terrain_from_dict(stairs({"length": 0.3}))
    with pytest.raises(ValueError, match="expected a number"):
        terrain_from_dict(stairs({"length": "long", "height": 0.05}))


def test_yaml_file_error_names_file(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text("type: stairs\nstairs:\n  steps:\n    - {length: 0.3, height: 0.5}\n")
    with pytest.raises(ValueError, match=r"t\.yaml: .*stairs.steps\[0\].height"):
        load_terrain(str(p))


@pytest.mark.parametrize("seed", range(200))
def test_random_stairs_bounds(seed):
    t = random_stairs(seed)
    h = np.array([s.height for s in t.steps])
    ln = np.array([s.length for s in t.steps])
    assert np.all((h >= PAPER_MIN_HEIGHT) & (h <= PAPER_MAX_HEIGHT))
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], h]))) <= PAPER_MAX_RISE + 1e-12)  # floor -> 1st too
    assert np.all((ln >= RANDOM_MIN_LENGTH - 1e-12) & (ln <= RANDOM_MAX_LENGTH + 1e-12))
    assert ln.sum() == pytest.approx(2.4)


def test_random_stairs_reproducible_and_varied():
    assert random_stairs(3) == random_stairs(3)
    assert random_stairs(3) != random_stairs(4)


def test_paper_stairs_bounds():
    t = paper_stairs()
    h = np.array([s.height for s in t.steps])
    assert t.end_x - t.start_x == pytest.approx(2.4)
    assert h.min() >= PAPER_MIN_HEIGHT and h.max() <= PAPER_MAX_HEIGHT
    assert np.abs(np.diff(np.concatenate([[0.0], h]))).max() <= PAPER_MAX_RISE
    assert terrain_from_dict(t.to_dict()) == t


def test_boxes_in_compiled_model():
    t = terrain_from_dict(stairs({"length": 0.3, "height": 0.04}, {"length": 0.2, "height": 0.07}, width=1.5))
    model = robot_model.load_model(t)
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    g0, g1 = model.geom("terrain_step_0"), model.geom("terrain_step_1")
    np.testing.assert_allclose(d.geom_xpos[g0.id], [0.65, 0.0, 0.02])
    np.testing.assert_allclose(g0.size, [0.15, 0.75, 0.02])
    np.testing.assert_allclose(d.geom_xpos[g1.id], [0.9, 0.0, 0.035])
    floor = model.geom("floor")
    for g in (g0, g1):
        assert g.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        np.testing.assert_allclose(g.friction, floor.friction)
        np.testing.assert_allclose(g.solref, floor.solref)
        assert (g.contype[0], g.conaffinity[0], g.condim[0]) == (
            floor.contype[0],
            floor.conaffinity[0],
            floor.condim[0],
        )
    assert t.height_at(0.7) == 0.04 and t.height_at(0.85) == 0.07 and t.height_at(1.1) == 0.0


def test_a_foot_rests_on_a_step():
    """A step under the feet holds them up: after 0.2 s the soles are at the box top, not the floor."""
    from biped_sim.simulator import SimConfig, Simulator

    t = terrain_from_dict({"stairs": {"start_x": -0.5, "steps": [{"length": 1.0, "height": 0.05}]}})
    sim = Simulator(SimConfig(terrain=t))
    sim.data.qpos[sim.robot.root_pos.start + 2] += 0.05
    import mujoco as mj

    mj.mj_forward(sim.model, sim.data)
    for _ in range(200):
        sim.step(np.zeros(10))
    assert sim.site_pos("left_foot")[2] == pytest.approx(0.05, abs=0.01)


def test_shipped_terrain_files():
    """The YAML files users pass as terrain_file: the paper's stairs are paper_stairs(); flat is flat."""
    from pathlib import Path

    config = Path(__file__).resolve().parents[2] / "biped_bringup" / "config"
    assert load_terrain(str(config / "terrain_paper_stairs.yaml")) == paper_stairs()
    assert load_terrain(str(config / "terrain_flat.yaml")).is_flat
