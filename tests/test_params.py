"""Parameter dataclasses: validation names the field, value and range; presets cite sources."""

import dataclasses
import math

import pytest

import trackopt
from trackopt.params import Soil, Vehicle

VEH = dict(mass=1000.0, contact_length=2.0, track_width=0.3, tread=1.5, cg_height=0.5,
           sprocket_radius=0.2)
SOIL = dict(cohesion=1000.0, friction_angle=0.5, shear_modulus=0.02)

BAD_VEHICLE = [
    ("mass", 0.0), ("mass", -1.0), ("mass", float("nan")), ("mass", "heavy"),
    ("contact_length", 0.0), ("track_width", -0.1), ("tread", 0.0), ("cg_height", -0.1),
    ("sprocket_radius", 0.0), ("yaw_inertia", -5.0), ("drag_coefficient", -0.1),
    ("frontal_area", -1.0), ("mass_coefficient", 0.9), ("max_power", 0.0), ("max_speed", -1.0),
    ("cg_offset", 1.5), ("track_width", 2.0),
]
BAD_SOIL = [
    ("cohesion", -1.0), ("friction_angle", -0.1), ("friction_angle", math.pi / 2),
    ("shear_modulus", 0.0), ("n", 0.0), ("k_c", -1.0), ("k_phi", -2.0), ("unit_weight", -1.0),
    ("K_pc", -1.0), ("K_pgamma", -1.0), ("rolling_f0", -0.01), ("rolling_f0", 1.5),
    ("rolling_fs", -1.0), ("mu_max", 0.0), ("a_e", 1.0), ("a_e", 0.0),
    ("friction_coefficient", 0.0), ("cohesion", True),
]


@pytest.mark.parametrize("name,value", BAD_VEHICLE, ids=[f"{n}={v}" for n, v in BAD_VEHICLE])
def test_bad_vehicle_field_is_named(name, value):
    with pytest.raises(ValueError, match=rf"Vehicle\.{name}"):
        Vehicle(**{**VEH, name: value})


@pytest.mark.parametrize("name,value", BAD_SOIL, ids=[f"{n}={v}" for n, v in BAD_SOIL])
def test_bad_soil_field_is_named(name, value):
    kw = {**SOIL, name: value}
    if name in ("n", "k_c", "k_phi"):
        kw.update({k: kw.get(k, 1.0) for k in ("n", "k_c", "k_phi")})
        kw[name] = value
    with pytest.raises(ValueError, match=rf"Soil\.{name}"):
        Soil(**kw)


def test_range_error_states_the_range():
    with pytest.raises(ValueError, match=r"accepted range \[0\.1, 1e\+07\] kg"):
        Vehicle(**{**VEH, "mass": -3.0})


def test_bekker_parameters_come_together():
    with pytest.raises(ValueError, match="k_c, k_phi"):
        Soil(**SOIL, n=1.0)


def test_missing_required_field_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="sprocket_radius"):
        Vehicle(**{k: v for k, v in VEH.items() if k != "sprocket_radius"})


def test_frozen_and_replace_validates():
    v = Vehicle(**VEH)
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.mass = 3.0
    assert v.replace(mass=2000.0).mass == 2000.0
    with pytest.raises(ValueError, match="Vehicle.mass"):
        v.replace(mass=-1.0)
    with pytest.raises(ValueError, match="no field 'masss'"):
        v.replace(masss=1.0)


@pytest.mark.parametrize("cls", [Vehicle, Soil])
def test_every_physical_field_is_documented(cls):
    described = {d["name"]: d for d in cls.describe()}
    for f in dataclasses.fields(cls):
        if f.name in ("name", "source"):
            continue
        assert f.name in described, f"{cls.__name__}.{f.name} has no documentation"
        assert described[f.name]["doc"] and described[f.name]["unit"]


@pytest.mark.parametrize("name", sorted(trackopt.vehicles))
def test_vehicle_presets_cite_a_table(name):
    v = trackopt.vehicles[name]
    assert v.name == name and "Table" in v.source


@pytest.mark.parametrize("name", sorted(trackopt.soils))
def test_soil_presets_cite_a_table(name):
    s = trackopt.soils[name]
    assert s.name == name and "Table" in s.source


def test_preset_values_from_the_tables():
    kar = trackopt.vehicles["kar"]
    assert kar.weight == pytest.approx(178e3) and kar.tread == 2.3495
    tang = trackopt.vehicles["tang2017"]
    assert (tang.mass, tang.contact_length, tang.tread, tang.track_width) == (20380, 4.51, 2.84, 0.38)
    apc = trackopt.vehicles["apc"]
    assert apc.mass == pytest.approx(8572.9, abs=0.1)          # 18900 lb
    assert apc.contact_length == pytest.approx(2.667)           # 105 in
    assert apc.inertia == pytest.approx(10394.6, rel=1e-4)      # 92000 lbf in s^2
    sand = trackopt.soils["dry_sand"]
    assert sand.cohesion == 1040 and math.degrees(sand.friction_angle) == pytest.approx(28)


def test_new_ground_clay_mapping_matches_baladi_envelope_at_nominal_pressure():
    """The Janosi-Hanamoto strength equals Baladi's eq. 1 at the APC's nominal ground pressure."""
    from trackopt.presets import PSI
    clay, apc = trackopt.soils["new_ground_clay"], trackopt.vehicles["apc"]
    p = apc.weight / 2 / apc.contact_area
    tau_baladi = (5.0 - 4.06 * math.exp(-0.22 * p / PSI)) * PSI
    tau_ours = clay.cohesion + p * math.tan(clay.friction_angle)
    assert tau_ours == pytest.approx(tau_baladi, rel=1e-3)   # p via g = 9.81 vs lbf: 0.03 %


def test_unknown_preset_suggests():
    with pytest.raises(KeyError, match="did you mean dry_sand"):
        trackopt.soils["dry_snad"]


def test_one_unknown_key_check_names_the_key_and_what_is_accepted():
    """trackopt._validate.check_keys is the one unknown-key check of every file table, study and
    parts dict: the first unknown key as where.key, the others, and the accepted keys."""
    from trackopt._validate import check_keys

    check_keys("limits", {"max_speed": 1.0}, ("max_speed", "max_power"))
    with pytest.raises(ValueError, match=r"^limits\.max_sped: unknown key \(accepted in \[limits\]: "
                                         r"max_speed, max_power\)$"):
        check_keys("limits", {"max_sped": 1.0}, ("max_speed", "max_power"))
    with pytest.raises(ValueError, match=r"^terrain\.a: unknown key \(and b\) \(accepted in \[terrain\] "
                                         r"for type = \"plane\": slope_deg, uphill_deg\)$"):
        check_keys("terrain", {"a": 1, "b": 2}, {"uphill_deg", "slope_deg"}, qualifier='for type = "plane"')
    with pytest.raises(ValueError, match=r"^drive_path\.x: unknown key \(accepted: soil\)$"):
        check_keys("drive_path", {"x": 1}, ("soil",), table=False)
