"""Generates ``bittle.urdf``: a model of the Petoi Bittle from its published dimensions and measured masses.

Run ``python -m sweep.trial.robots.bittle.build`` to rewrite the URDF; ``tests/test_bittle_model.py`` checks that the
committed file is this script's output and that the loaded model has these masses and lengths.

Sources of the numbers (all SI):
- Petoi's dimension drawing (docs.petoi.com): shoulder axes 105 mm apart front-to-back and 97 mm side-to-side,
  foot track 68 mm, thigh (shoulder axis to knee axis) 46 mm, shank (knee axis to foot) 48 mm, foot 11 mm across.
- Overall size about 20 x 11 x 11 cm (third-party measurement): the body box is 200 mm long.
- Mass 273.5 g measured with battery: battery 55 g, servos 10.7 g each (eight in the legs, one in the head).
  The shoulder servos sit in the body at the shoulders, the knee servos at the knees (end of the thigh).
- Joint convention = the OpenCat firmware's (joints 8-15): zero is thigh straight down and shank pointing
  forward; both joints turn about +y (left), so a positive shoulder swings the foot backward and a positive
  knee turns the shank down. ``balance`` (+30 deg, +30 deg) puts the foot under the shoulder, the shoulder axis
  ~87 mm above the floor (the real robot: about 90 mm).
Not modelled: the springs in the legs, the head's motion, the exact shape of the shell (boxes and a sphere).
"""

from __future__ import annotations

import math
from pathlib import Path

# ---- dimensions (m)
SHOULDER_X = 0.105 / 2  # shoulder axes 105 mm apart front-to-back
SHOULDER_Y = 0.097 / 2  # shoulder axes 97 mm apart side-to-side
LEG_Y = 0.068 / 2  # foot track 68 mm: the legs move in planes 34 mm either side of the centre line
THIGH = 0.046  # shoulder axis to knee axis
SHANK = 0.048  # knee axis to foot centre
FOOT_R = 0.011 / 2  # foot diameter 11 mm
BODY = (0.200, 0.056, 0.045)  # body box: 200 mm overall length; width inside the legs; shell height
LIMB_W = 0.010  # width and depth of the thigh and shank boxes

# ---- masses (kg)
TOTAL = 0.2735  # measured, with battery
SERVO = 0.0107  # one P1S/P1L servo
THIGH_SHELL = 0.0050  # plastic of one thigh (estimate)
SHANK_SHELL = 0.0045  # plastic of one shank with its spring (estimate)
FOOT = 0.0015  # rubber foot (estimate)
THIGH_MASS = THIGH_SHELL + SERVO  # the knee servo rides at the knee end of the thigh
LEG_MASS = THIGH_MASS + SHANK_SHELL + FOOT
BODY_MASS = TOTAL - 4 * LEG_MASS  # frame, board, head and its servo, battery, four shoulder servos

# ---- joints
SHOULDER_LIMITS = (-math.radians(90), math.radians(120))  # rad, mechanical range used by the model
KNEE_LIMITS = (-math.radians(80), math.radians(120))
EFFORT = 0.2  # N*m, as robot.motor.force_nm (not an official figure)
VELOCITY = 14.96  # rad/s, 0.07 s per 60 deg

LEGS = {  # name: (x sign, y sign)
    "LF": (1, 1),
    "RF": (1, -1),
    "LH": (-1, 1),
    "RH": (-1, -1),
}


def box_inertia(m: float, sx: float, sy: float, sz: float) -> tuple[float, float, float]:
    """Principal moments (kg m^2) of a uniform box of mass m and sides sx, sy, sz (m)."""
    return (m * (sy**2 + sz**2) / 12, m * (sx**2 + sz**2) / 12, m * (sx**2 + sy**2) / 12)


def _inertial(m: float, xyz: tuple[float, float, float], moments: tuple[float, float, float]) -> str:
    ixx, iyy, izz = moments
    return (
        f'    <inertial>\n      <origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>\n'
        f'      <mass value="{m:.6g}"/>\n'
        f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>\n    </inertial>\n'
    )


def _box(xyz: tuple[float, float, float], size: tuple[float, float, float], rgba: str) -> str:
    origin = f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>'
    geom = f'<geometry><box size="{size[0]:.6g} {size[1]:.6g} {size[2]:.6g}"/></geometry>'
    return (
        f'    <visual>{origin}{geom}<material name="c{rgba.replace(" ", "_")}"><color rgba="{rgba}"/>'
        f"</material></visual>\n    <collision>{origin}{geom}</collision>\n"
    )


def thigh_inertial() -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
    """Shell (a box along -z) plus the knee servo (a point at the knee): mass, centre of mass, moments."""
    z_shell, z_servo = -THIGH / 2, -THIGH
    zc = (THIGH_SHELL * z_shell + SERVO * z_servo) / THIGH_MASS
    ix, iy, iz = box_inertia(THIGH_SHELL, LIMB_W, LIMB_W, THIGH)
    shift = THIGH_SHELL * (z_shell - zc) ** 2 + SERVO * (z_servo - zc) ** 2
    servo_own = box_inertia(SERVO, 0.023, 0.012, 0.022)  # the servo's own box, 23 x 12 x 22 mm
    return THIGH_MASS, (0.0, 0.0, zc), (ix + shift + servo_own[0], iy + shift + servo_own[1], iz + servo_own[2])


def urdf() -> str:
    parts = [
        '<?xml version="1.0"?>\n',
        # The header names this generator by its path before the layers (now sweep/trial/robots/bittle/build.py):
        # the URDF's bytes are in every Bittle trial key, and a new header would make old runs unresumable.
        "<!-- Generated by sweep/robots/bittle/build.py: edit that file, not this one. Sources of every number\n"
        "     are in its docstring. Joint angles are the OpenCat firmware's (rad): zero = thigh down, shank forward;\n"
        "     positive shoulder swings the foot backward; balance = +30 deg on every joint. -->\n",
        '<robot name="bittle">\n',
        '  <link name="body">\n',
        _inertial(BODY_MASS, (0, 0, 0), box_inertia(BODY_MASS, *BODY)),
        _box((0, 0, 0), BODY, "0.9 0.55 0.1 1"),
        "  </link>\n",
    ]
    tm, tcom, tmom = thigh_inertial()
    shank_mom = box_inertia(SHANK_SHELL, SHANK, LIMB_W, LIMB_W)
    foot_mom = (2 / 5 * FOOT * FOOT_R**2,) * 3
    for leg, (sx, sy) in LEGS.items():
        ly = sy * (LEG_Y - SHOULDER_Y)  # from the shoulder axis origin to the leg's plane, along y
        parts += [
            f'  <link name="{leg}_thigh">\n',
            _inertial(tm, (tcom[0], ly, tcom[2]), tmom),
            _box((0, ly, -THIGH / 2), (LIMB_W, LIMB_W, THIGH), "0.2 0.2 0.2 1"),
            "  </link>\n",
            f'  <joint name="{leg}_shoulder" type="revolute">\n',
            f'    <parent link="body"/><child link="{leg}_thigh"/>\n',
            f'    <origin xyz="{sx * SHOULDER_X:.6g} {sy * SHOULDER_Y:.6g} 0"/><axis xyz="0 1 0"/>\n',
            f'    <limit lower="{SHOULDER_LIMITS[0]:.6g}" upper="{SHOULDER_LIMITS[1]:.6g}" '
            f'effort="{EFFORT}" velocity="{VELOCITY}"/>\n',
            "  </joint>\n",
            f'  <link name="{leg}_shank">\n',
            _inertial(SHANK_SHELL, (SHANK / 2, 0, 0), shank_mom),
            _box((SHANK / 2, 0, 0), (SHANK, LIMB_W, LIMB_W), "0.2 0.2 0.2 1"),
            "  </link>\n",
            f'  <joint name="{leg}_knee" type="revolute">\n',
            f'    <parent link="{leg}_thigh"/><child link="{leg}_shank"/>\n',
            f'    <origin xyz="0 {ly:.6g} {-THIGH:.6g}"/><axis xyz="0 1 0"/>\n',
            f'    <limit lower="{KNEE_LIMITS[0]:.6g}" upper="{KNEE_LIMITS[1]:.6g}" '
            f'effort="{EFFORT}" velocity="{VELOCITY}"/>\n',
            "  </joint>\n",
            f'  <link name="{leg}_foot">\n',
            _inertial(FOOT, (0, 0, 0), foot_mom),
            f'    <visual><geometry><sphere radius="{FOOT_R:.6g}"/></geometry></visual>\n',
            f'    <collision><geometry><sphere radius="{FOOT_R:.6g}"/></geometry></collision>\n',
            "  </link>\n",
            f'  <joint name="{leg}_foot_fixed" type="fixed">\n',
            f'    <parent link="{leg}_shank"/><child link="{leg}_foot"/><origin xyz="{SHANK:.6g} 0 0"/>\n',
            "  </joint>\n",
        ]
    parts.append("</robot>\n")
    return "".join(parts)


URDF_PATH = Path(__file__).with_name("bittle.urdf")


if __name__ == "__main__":
    URDF_PATH.write_text(urdf())
    print(f"wrote {URDF_PATH} (total mass {BODY_MASS + 4 * LEG_MASS:.4f} kg, body {BODY_MASS:.4f} kg)")
