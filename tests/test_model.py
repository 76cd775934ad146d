"""The biped model: anthropometry (Winter 2009, Table 4.1), naming, sign conventions, errors."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ca_biped import constants as C
from ca_biped.exceptions import ModelError
from ca_biped.sim.model import ModelVariant, build_model, default_model_path, model_sha256
from ca_biped.sim.simulation import Simulation

H = C.BODY_HEIGHT_M
M = C.BODY_MASS_KG
ROOT = Path(__file__).resolve().parents[1]


def _body(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def test_total_mass_within_one_percent(biped_model: mujoco.MjModel) -> None:
    assert biped_model.body_subtreemass[0] == pytest.approx(70.0, rel=0.01)


@pytest.mark.parametrize(
    ("segment", "bodies"),
    [
        ("hat", ("trunk",)),
        ("thigh", C.SEGMENT_BODIES["thigh"]),
        ("shank", C.SEGMENT_BODIES["shank"]),
        ("foot", C.SEGMENT_BODIES["foot"]),
    ],
)
def test_segment_masses_match_winter(
    biped_model: mujoco.MjModel, segment: str, bodies: tuple[str, ...]
) -> None:
    expected = C.MASS_FRACTIONS[segment] * M
    for name in bodies:
        assert biped_model.body_mass[_body(biped_model, name)] == pytest.approx(expected, rel=0.02)


@pytest.mark.parametrize(("segment", "child"), [("thigh", "shank"), ("shank", "foot")])
def test_segment_lengths_match_winter(
    biped_model: mujoco.MjModel, segment: str, child: str
) -> None:
    expected = C.LENGTH_FRACTIONS[segment] * H
    for side in C.LEGS:
        length = np.linalg.norm(biped_model.body_pos[_body(biped_model, f"{side}_{child}")])
        assert length == pytest.approx(expected, rel=0.02)


def test_foot_length_and_ankle_height(biped_model: mujoco.MjModel) -> None:
    for side in C.LEGS:
        heel = mujoco.mj_name2id(biped_model, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_heel")
        toe = mujoco.mj_name2id(biped_model, mujoco.mjtObj.mjOBJ_GEOM, f"{side}_toe")
        r = biped_model.geom_size[heel, 0]
        length = biped_model.geom_pos[toe, 0] - biped_model.geom_pos[heel, 0] + 2 * r
        assert length == pytest.approx(C.LENGTH_FRACTIONS["foot"] * H, rel=0.02)
        ankle_height = -(biped_model.geom_pos[heel, 2] - r)
        assert ankle_height == pytest.approx(C.LENGTH_FRACTIONS["ankle_height"] * H, rel=0.02)


def test_every_element_is_named(biped_model: mujoco.MjModel) -> None:
    m = biped_model
    kinds = {
        mujoco.mjtObj.mjOBJ_BODY: range(1, m.nbody),  # body 0 is MuJoCo's world
        mujoco.mjtObj.mjOBJ_JOINT: range(m.njnt),
        mujoco.mjtObj.mjOBJ_GEOM: range(m.ngeom),
        mujoco.mjtObj.mjOBJ_ACTUATOR: range(m.nu),
        mujoco.mjtObj.mjOBJ_SENSOR: range(m.nsensor),
        mujoco.mjtObj.mjOBJ_SITE: range(m.nsite),
    }
    for obj, ids in kinds.items():
        for i in ids:
            assert mujoco.mj_id2name(m, obj, i), f"unnamed {obj.name} #{i}"


def test_structure(biped_model: mujoco.MjModel) -> None:
    m = biped_model
    assert m.nq == 9 and m.nv == 9 and m.nu == 6
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert names == [*C.BASE_JOINT_NAMES, *C.JOINT_NAMES]
    # Human-plausible torque limits [N*m].
    limits = dict(zip(C.ACTUATOR_NAMES, m.actuator_forcerange[:, 1], strict=True))
    for name, limit in limits.items():
        low, high = (150, 200) if "ankle" in name else (150, 300)
        assert low <= limit <= high, name
    assert np.all(m.actuator_forcerange[:, 0] == -m.actuator_forcerange[:, 1])


def test_friction_and_collisions(biped_model: mujoco.MjModel) -> None:
    m = biped_model
    for name in (*C.HEEL_GEOMS, *C.TOE_GEOMS):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)
        assert 0.8 <= m.geom_friction[g, 0] <= 1.0
    # No geom of the walker collides with another geom of the walker.
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    walker = [g for g in range(m.ngeom) if g != floor]
    for a in walker:
        for b in walker:
            collide = (m.geom_contype[a] & m.geom_conaffinity[b]) or (
                m.geom_contype[b] & m.geom_conaffinity[a]
            )
            assert not collide, (a, b)


def _site_x(sim: Simulation, name: str) -> np.ndarray:
    sid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, name)
    return sim.data.site_xpos[sid].copy()


def _pose(sim: Simulation, **angles: float) -> None:
    q = np.zeros(6)
    for name, value in angles.items():
        q[sim.joint_index(name)] = value
    sim.set_pose(q, base_z_m=1.5)


def test_sign_convention_hip_flexion_moves_foot_forward() -> None:
    sim = Simulation()
    _pose(sim)
    hip = sim.data.xpos[_body(sim.model, "left_thigh")].copy()
    _pose(sim, left_hip=0.4)
    ankle = sim.data.xpos[_body(sim.model, "left_foot")]
    assert ankle[0] > hip[0] + 0.3


def test_sign_convention_knee_flexion_moves_ankle_behind_knee_line() -> None:
    sim = Simulation()
    _pose(sim, left_knee=0.6)
    knee = sim.data.xpos[_body(sim.model, "left_shank")]
    ankle = sim.data.xpos[_body(sim.model, "left_foot")]
    assert ankle[0] < knee[0] - 0.2


def test_sign_convention_ankle_dorsiflexion_raises_toe() -> None:
    sim = Simulation()
    _pose(sim)
    toe0 = sim.data.geom_xpos[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "left_toe")]
    z0 = float(toe0[2])
    _pose(sim, left_ankle=0.3)
    toe1 = sim.data.geom_xpos[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_GEOM, "left_toe")]
    assert toe1[2] > z0 + 0.03


def test_default_path_and_hash() -> None:
    path = default_model_path()
    assert path.is_file() and path.name == "biped.xml"
    assert len(model_sha256(path)) == 64


def test_checkout_and_packaged_model_are_byte_identical() -> None:
    # A checkout loads models/biped.xml, an installed package its own copy: one body, two files.
    checkout = ROOT / "models" / "biped.xml"
    packaged = ROOT / "src" / "ca_biped" / "models" / "biped.xml"
    assert checkout.read_bytes() == packaged.read_bytes(), (
        f"{checkout} and {packaged} differ; edit one and copy it over the other"
    )


def test_missing_model_names_path(tmp_path: Path) -> None:
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError, match=r"nope\.xml"):
        build_model(missing)


def test_malformed_model_names_path_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco>\n  <worldbody>\n    <geom type='sphere' size='abc'/>\n</mujoco>\n")
    with pytest.raises(ModelError, match=r"bad\.xml") as info:
        build_model(bad)
    assert "line" in str(info.value).lower()


@pytest.mark.parametrize("slope", [math.nan, math.inf, 25.0, -30.0, "4"])
def test_bad_slope(slope: object) -> None:
    with pytest.raises(ValueError, match="slope_deg"):
        ModelVariant(slope_deg=slope)  # type: ignore[arg-type]


def test_bad_scale() -> None:
    with pytest.raises(ValueError, match="mass_scale"):
        ModelVariant(mass_scale={"arm": 1.1})
    with pytest.raises(ValueError, match="length_scale"):
        ModelVariant(length_scale={"thigh": 0.0})


def test_mass_and_length_variants() -> None:
    model = build_model(
        variant=ModelVariant(mass_scale={"thigh": 1.1}, length_scale={"shank": 0.9})
    )
    thigh = _body(model, "left_thigh")
    foot = _body(model, "left_foot")
    assert model.body_mass[thigh] == pytest.approx(7.7)
    assert np.linalg.norm(model.body_pos[foot]) == pytest.approx(0.9 * 0.4305)
