"""An MJCF (MuJoCo XML) model of the pendulum, built from :class:`PendulumParams`.

The body frames reproduce the package's geometry (``docs/theory.md``)::

    frame 1 = Ry(tilt) Rz(theta)                      body "arm", hinge "theta" about z
    frame 2 = frame 1 . X(L1) Ry(axis_angle) Rz(phi)  body "pendulum", hinge "phi" about z

MuJoCo composes a body's frame as parent frame . (pos, quat) . joint rotation, so
the arm gets ``quat = Ry(tilt)``, the pendulum ``pos = (L1, 0, 0)`` and
``quat = Ry(axis_angle)``, and both hinges the local axis ``(0, 0, 1)``. Masses,
centres of mass (``(xi, 0, 0)``) and principal moments are explicit
``<inertial>`` elements aligned with the body frames; geoms are for display only
(``inertiafromgeom="false"``, no contacts). No stiffness, friction loss or limits;
gravity ``(0, 0, -g)``; the RK4 integrator with a fixed time step.

Forces on the joints (:class:`~spatial_pendulum.model.forces.Forces`, optional):
the viscous coefficients b1, b2 are the hinges' ``damping`` (MuJoCo's passive
force -b qvel, explicit under RK4: the same term); each joint with a torque (or a
torque limit) gets a ``motor`` actuator (gear 1, so that its force is ``ctrl``
in N m) whose ``ctrlrange`` is the limit, which MuJoCo clamps as the package
saturates. MuJoCo holds ``ctrl`` over a step (the caller sets it before each
step), where the package evaluates the torque at every stage: for a constant
torque the two are the same ODE, for a time table or a feedback law they differ
by O(dt). Smoothed Coulomb friction has no counterpart (MuJoCo's ``frictionloss``
is a constraint, not tanh): it is refused.

Two facts of MuJoCo shape the model, and every departure from the parameters is
listed in :attr:`MjcfModel.notes`:

* MuJoCo refuses a moving body whose mass or any principal moment is below
  ``mjMINVAL`` (1e-15), so moments below ``floor`` (default 1e-14 kg m^2) are
  raised to it in the MJCF only. A thin rod's J_x2 = 0 is the usual case; the
  change of the mass matrix is at most ``floor``.
* MuJoCo refuses moments that break the triangle inequality ("inertia must
  satisfy A + B >= C"), which the paper's eq. 7 (J_x2 = J_y2 = 0, J_z2 > 0) does.
  Under ``inertia_model="paper"`` body 2 is therefore a point-like mass (all three
  moments at the floor) and J_z2 enters as an armature. Body 2 spins about its
  joint axis z2 at omega_z2 = theta' cos(axis_angle) + phi', so eq. 7 adds
  ``J_z2 omega_z2^2 / 2`` to T, i.e. ``J_z2 [[cos^2 a, cos a], [cos a, 1]]`` to M,
  with constant coefficients (no velocity terms). With perpendicular axes
  (the paper's a = pi/2) this is exactly ``armature = J_z2`` on joint "phi", which
  adds J_z2 to the (phi, phi) entry of M only. For other axis angles a joint
  armature would miss the (theta, theta) and (theta, phi) entries; the same term is
  then built exactly as the armature of a fixed tendon of length
  ``cos(a) theta + phi``. ``balanceinertia`` is never used: it changes the physics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from spatial_pendulum.errors import ParameterError
from spatial_pendulum.model import _equations as eq
from spatial_pendulum.model.forces import Forces
from spatial_pendulum.model.params import PendulumParams

#: Smallest principal moment written to the MJCF [kg m^2]; MuJoCo's mjMINVAL is 1e-15.
FLOOR = 1e-14
#: |cos(axis_angle)| below which the axes count as perpendicular (cos(pi/2) = 6e-17).
PERPENDICULAR_COS = 1e-15

PaperArmature = Literal["auto", "joint", "tendon"]
CONSTRUCTIONS = {
    "bodies": "rigid bodies with the given principal moments",
    "joint": "point-like body 2 plus armature = J_z2 on joint phi",
    "tendon": "point-like body 2 plus armature = J_z2 on the fixed tendon cos(a) theta + phi",
}


@dataclass(frozen=True)
class MjcfModel:
    """An MJCF document and how it represents the parameters.

    Attributes
    ----------
    xml : str
        The MJCF document.
    params : PendulumParams
        The parameters it was built from.
    construction : {"bodies", "joint", "tendon"}
        How body 2's inertia is represented (see the module docstring).
    inertia1, inertia2 : tuple of 3 floats
        Principal moments written for the arm and the pendulum [kg m^2].
    armature : float
        Armature of joint "phi" or of the tendon [kg m^2]; 0 under "bodies".
    timestep : float
        MuJoCo's RK4 step [s].
    notes : tuple of str
        Every way in which the MJCF departs from the parameters, in words.
    forces : Forces or None
        The forces on the joints it represents (damping, motors).
    actuators : tuple of int
        The joints (0: theta, 1: phi) of the motors, in the order of ``ctrl``.
    """

    xml: str
    params: PendulumParams
    construction: str
    inertia1: tuple[float, float, float]
    inertia2: tuple[float, float, float]
    armature: float
    timestep: float
    notes: tuple[str, ...]
    forces: Forces | None = None
    actuators: tuple[int, ...] = ()

    def compile(self) -> Any:
        """The compiled ``mujoco.MjModel`` (imports mujoco)."""
        from spatial_pendulum.validate._mujoco import import_mujoco

        mujoco = import_mujoco()
        try:
            return mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            raise ParameterError(f"MuJoCo refused the generated model: {exc}") from exc

    @property
    def equivalent_vector(self) -> tuple[float, ...] | None:
        """The package's parameter vector (order of ``_equations.PARAMETERS``) that
        describes this MJCF exactly: the floors folded in, and the armature added to
        J_z2 (both enter T as J_z2 omega_z2^2 / 2). ``None`` for a joint armature
        with non-perpendicular axes, which no parameter vector represents."""
        if self.construction == "joint" and not self.perpendicular:
            return None
        v = list(self.params.vector)
        v[eq.IDX_J_G1] = self.inertia1[2]
        v[eq.IDX_J_x2], v[eq.IDX_J_y2] = self.inertia2[0], self.inertia2[1]
        v[eq.IDX_J_z2] = self.inertia2[2] + self.armature
        return tuple(v)

    @property
    def perpendicular(self) -> bool:
        """Whether the joint axes are perpendicular (to rounding)."""
        return abs(math.cos(self.params.axis_angle)) < PERPENDICULAR_COS

    def summary(self) -> dict[str, Any]:
        return {
            "construction": self.construction,
            "description": CONSTRUCTIONS[self.construction],
            "inertia1": list(self.inertia1),
            "inertia2": list(self.inertia2),
            "armature": self.armature,
            "timestep": self.timestep,
            "notes": list(self.notes),
            **({"damping": [self.forces.friction.b1, self.forces.friction.b2],
                "motors": [("theta", "phi")[k] for k in self.actuators],
                "ctrlrange": [(self.forces.torque1, self.forces.torque2)[k].limit
                              for k in self.actuators]}
               if self.forces is not None else {}),
        }


def _f(x: float) -> str:
    """A float in full precision (repr round-trips exactly)."""
    return repr(float(x))


def _quat_y(angle: float) -> str:
    """MuJoCo quaternion (w, x, y, z) of a rotation by ``angle`` about y."""
    return f"{_f(math.cos(angle / 2))} 0 {_f(math.sin(angle / 2))} 0"


def _floored(name: str, moments: tuple[float, float, float], floor: float,
             notes: list[str]) -> tuple[float, float, float]:
    out = [max(float(v), floor) for v in moments]
    for i, (v, w) in enumerate(zip(moments, out, strict=True)):
        if w != v:
            notes.append(f"{name}[{i}] = {v!r} kg m^2 raised to {w!r} in the MJCF only "
                         "(MuJoCo refuses moments below mjMINVAL = 1e-15)")
    # PendulumParams admits the triangle inequality up to a relative 1e-9 (rounding of
    # the inputs); MuJoCo tests it exactly. Close such a gap on the smaller moment.
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        gap = out[c] - out[a] - out[b]
        if gap > 0:
            k = a if out[a] <= out[b] else b
            notes.append(f"{name}[{k}] raised by {gap:.3g} kg m^2 so that the moments "
                         "satisfy the triangle inequality exactly, as MuJoCo requires")
            out[k] += gap
    return (out[0], out[1], out[2])


def build_mjcf(
    params: PendulumParams,
    *,
    timestep: float = 1e-4,
    floor: float = FLOOR,
    paper_armature: PaperArmature = "auto",
    forces: Forces | None = None,
) -> MjcfModel:
    """Build the MJCF model of ``params`` (with ``forces``: joint damping and motors).

    Parameters
    ----------
    params : PendulumParams
    timestep : float
        RK4 step of MuJoCo [s].
    floor : float
        Smallest principal moment written [kg m^2], >= 1e-15.
    paper_armature : {"auto", "joint", "tendon"}
        Under ``inertia_model="paper"``: where J_z2 goes. ``"auto"`` uses the joint
        armature where the axes are perpendicular (exact there) and the tendon
        elsewhere; ``"joint"`` forces the joint armature (exact only for
        perpendicular axes; kept to measure what it misses).
    forces : Forces, optional
        Viscous friction as joint damping, torques as motors (see the module
        docstring); Coulomb friction is refused.

    Returns
    -------
    MjcfModel
    """
    if not isinstance(params, PendulumParams):
        raise TypeError(f"params must be a PendulumParams, got {type(params).__name__}")
    if not (math.isfinite(timestep) and timestep > 0):
        raise ParameterError(f"timestep must be > 0 s, got {timestep!r}")
    if not (math.isfinite(floor) and floor >= 1e-15):
        raise ParameterError(f"floor must be >= 1e-15 kg m^2 (mjMINVAL), got {floor!r}")
    if paper_armature not in ("auto", "joint", "tendon"):
        raise ParameterError(
            f'paper_armature must be "auto", "joint" or "tendon", got {paper_armature!r}')
    b1, b2 = params.body1, params.body2
    notes: list[str] = []
    damping = ("", "")  # the free pendulum's MJCF stays as it was: no attribute
    actuators: tuple[int, ...] = ()
    motors = ""
    if forces is not None:
        fr = forces.friction
        if forces.motor is not None:
            raise ParameterError("MuJoCo validation of a DC motor ([motor]) is not supported "
                                 "yet: validate with the motor's torque as [torque] and its "
                                 "back EMF as [joints] b1")
        if fr.coulomb1 or fr.coulomb2:
            raise ParameterError("MuJoCo has no smoothed Coulomb friction (its frictionloss "
                                 "is a constraint): validate with [joints] coulomb1 = "
                                 "coulomb2 = 0")
        damping = (f' damping="{_f(fr.b1)}"' if fr.b1 else "",
                   f' damping="{_f(fr.b2)}"' if fr.b2 else "")
        torques = (forces.torque1, forces.torque2)
        actuators = tuple(k for k in (0, 1)
                          if torques[k].kind != "none" or torques[k].limit is not None)
        lines = []
        for k in actuators:
            lim = torques[k].limit
            rng = (f'ctrllimited="true" ctrlrange="{_f(-lim)} {_f(lim)}"' if lim is not None
                   else 'ctrllimited="false"')
            lines.append(f'    <motor name="u{k + 1}" joint="{("theta", "phi")[k]}" '
                         f'gear="1" {rng}/>')
        if lines:
            motors = "  <actuator>\n" + "\n".join(lines) + "\n  </actuator>\n"
        if fr.b1 or fr.b2:
            notes.append(f"viscous friction as joint damping: theta {fr.b1!r}, phi {fr.b2!r} "
                         "N m s/rad")
        if actuators:
            notes.append("torques as motor actuators (gear 1) on "
                         + ", ".join(("theta", "phi")[k] for k in actuators)
                         + "; ctrl is held over each MuJoCo step")

    # Body 1 turns about z1 only (omega1 = theta' z1): only its moment about z1 enters.
    j1 = b1.inertia_z
    iz = max(j1, floor)
    inertia1 = (floor, iz, iz)  # a valid rigid body for any iz >= floor
    if iz != j1:
        notes.append(f"body1.inertia_z = {j1!r} kg m^2 raised to {inertia1[2]!r} in the "
                     "MJCF only (MuJoCo refuses moments below mjMINVAL = 1e-15)")
    notes.append("body 1's moments about x1 and y1 do not enter the dynamics "
                 "(omega1 = theta' z1); written as (floor, J_G1, J_G1)")

    cos_a = math.cos(params.axis_angle)
    armature = 0.0
    tendon = ""
    joint2_armature = "0"
    if params.inertia_model == "full":
        construction = "bodies"
        inertia2 = _floored("body2.inertia", b2.inertia, floor, notes)
    else:
        jz = params.effective_inertia2[2]
        perpendicular = abs(cos_a) < PERPENDICULAR_COS
        construction = ("joint" if paper_armature == "joint"
                        or (paper_armature == "auto" and perpendicular) else "tendon")
        inertia2 = (floor, floor, floor)
        armature = jz
        notes.append(
            "inertia model 'paper' (eq. 7: J_x2 = J_y2 = 0) breaks the triangle "
            "inequality J_x2 + J_y2 >= J_z2, which MuJoCo refuses; body 2 is a "
            f"point-like mass (moments {floor!r} kg m^2) and J_z2 = {jz!r} kg m^2 is an "
            "armature (balanceinertia is not used: it changes the physics)"
        )
        if construction == "joint":
            joint2_armature = _f(jz)
            if perpendicular:
                notes.append(
                    "armature on joint phi adds J_z2 to the (phi, phi) entry of M only; "
                    "with perpendicular axes body 2 spins about z2 at phi' exactly, so "
                    "this is the paper's J_z2 phi'^2 / 2"
                )
            else:
                notes.append(
                    f"axis_angle = {math.degrees(params.axis_angle):.6g} deg: body 2 "
                    "spins about z2 at theta' cos(a) + phi', and armature on joint phi "
                    f"misses J_z2 cos^2(a) = {jz * cos_a**2:.6g} in M[theta, theta] and "
                    f"J_z2 cos(a) = {jz * cos_a:.6g} in M[theta, phi]: NOT the paper's "
                    "model (use paper_armature='tendon')"
                )
        else:
            tendon = (
                "  <tendon>\n"
                f'    <fixed name="spin2" armature="{_f(jz)}">\n'
                f'      <joint joint="theta" coef="{_f(cos_a)}"/>\n'
                '      <joint joint="phi" coef="1"/>\n'
                "    </fixed>\n"
                "  </tendon>\n"
            )
            notes.append(
                "body 2 spins about z2 at theta' cos(a) + phi'; J_z2 is the armature "
                "of the fixed tendon cos(a) theta + phi, which adds "
                "J_z2 [[cos^2 a, cos a], [cos a, 1]] to M exactly (a joint armature "
                "would add only the (phi, phi) entry)"
            )
    radius = 0.01 * max(b1.length, b2.length)
    xml = f"""<mujoco model="spatial-pendulum">
  <!-- Generated by spatial_pendulum.validate.mjcf from PendulumParams.
       construction: {CONSTRUCTIONS[construction]} -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(timestep)}" integrator="RK4" gravity="0 0 {_f(-params.g)}">
    <flag contact="disable" autoreset="disable" energy="enable"/>
  </option>
  <default>
    <joint type="hinge" axis="0 0 1" damping="0" stiffness="0" armature="0"
           frictionloss="0" limited="false"/>
    <geom type="capsule" size="{_f(radius)}" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="arm" pos="0 0 0" quat="{_quat_y(params.tilt)}">
      <joint name="theta"{damping[0]}/>
      <inertial pos="{_f(b1.com)} 0 0" mass="{_f(b1.mass)}"
                diaginertia="{' '.join(_f(v) for v in inertia1)}"/>
      <geom fromto="0 0 0 {_f(b1.length)} 0 0" rgba="0.2 0.4 0.8 1"/>
      <body name="pendulum" pos="{_f(b1.length)} 0 0" quat="{_quat_y(params.axis_angle)}">
        <joint name="phi" armature="{joint2_armature}"{damping[1]}/>
        <inertial pos="{_f(b2.com)} 0 0" mass="{_f(b2.mass)}"
                  diaginertia="{' '.join(_f(v) for v in inertia2)}"/>
        <geom fromto="0 0 0 {_f(b2.length)} 0 0" rgba="0.9 0.5 0.1 1"/>
      </body>
    </body>
  </worldbody>
{tendon}{motors}</mujoco>
"""
    return MjcfModel(
        xml=xml,
        params=params,
        construction=construction,
        inertia1=inertia1,
        inertia2=inertia2,
        armature=armature,
        timestep=float(timestep),
        notes=tuple(notes),
        forces=forces,
        actuators=actuators,
    )
