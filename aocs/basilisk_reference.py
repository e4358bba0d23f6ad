"""A Basilisk closed-loop run of the study case's spacecraft: the benchmark's yardstick.

Issue 13 measures the FDI run against "the Basilisk dynamics-and-control-only run of the
same length measured on the same machine". This module builds that run with Basilisk
(``pip install bsk``; not a dependency of the package) from the study case: the hub's
mass and inertia, its constant disturbance torque, the four pyramid wheels (axes, J_w,
torque and speed limits, Coulomb and viscous friction) and the twelve thrusters
(positions, directions, maximum thrust), integrated by Basilisk's RK4 at the case's step
for the case's length. The flight software is Basilisk's own modules at the same step:
``simpleNav``, ``inertial3D`` (holding the initial attitude), ``attTrackingError``,
``mrpFeedback`` (tuned to the case's crossover) and ``rwMotorTorque``; and
``thrForceMapping`` with ``thrFiringSchmitt`` at the RCS cycle. It is a yardstick of
cost, not a second model of the thesis' run: no slews, no sensor noise, no estimator;
its attitude is not compared with this package's.

Examples
--------
>>> from aocs.basilisk_reference import basilisk_run_wall_s   # doctest: +SKIP
>>> basilisk_run_wall_s()                                      # doctest: +SKIP
2.1
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from aocs.model.case import StudyCase, load_case

__all__ = ["BasiliskRun", "basilisk_run_wall_s"]

_RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

#: Damping of the mrpFeedback loop about each axis.
_DAMPING = 0.7


def _require_basilisk() -> None:
    try:
        import Basilisk  # noqa: F401
    except ImportError as exc:
        raise ImportError(
            "the Basilisk reference run needs Basilisk: pip install bsk "
            "(in its own virtual environment: bsk pins older matplotlib and pandas)"
        ) from exc


class BasiliskRun:
    """The Basilisk simulation of the study case, built and ready to run.

    Parameters
    ----------
    case : StudyCase, optional
        The study case (the shipped one when omitted).
    t_end_s : float, optional
        Simulated time, s; the case's scenario length when omitted.

    Attributes
    ----------
    sim : Basilisk.utilities.SimulationBaseClass.SimBaseClass
        The simulation.
    spacecraft, wheels, thrusters
        Its spacecraft hub, reaction-wheel and thruster effectors.
    """

    def __init__(self, case: StudyCase | None = None, t_end_s: float | None = None):
        _require_basilisk()
        from Basilisk.architecture import messaging
        from Basilisk.fswAlgorithms import (
            attTrackingError,
            inertial3D,
            mrpFeedback,
            rwMotorTorque,
            thrFiringSchmitt,
            thrForceMapping,
        )
        from Basilisk.simulation import (
            extForceTorque,
            reactionWheelStateEffector,
            simpleNav,
            spacecraft,
            thrusterDynamicEffector,
        )
        from Basilisk.utilities import (
            RigidBodyKinematics,
            SimulationBaseClass,
            macros,
            simIncludeRW,
            simIncludeThruster,
        )

        case = load_case() if case is None else case
        self.case = case
        sim_spec, sc_spec, rw_spec, th_spec = (
            case.simulation,
            case.spacecraft,
            case.wheels,
            case.thrusters,
        )
        self.t_end_s = sim_spec.t_end_s if t_end_s is None else float(t_end_s)
        if not self.t_end_s > 0.0:
            raise ValueError(f"t_end_s must be > 0, got {t_end_s!r}")
        self._stop_ns = macros.sec2nano(self.t_end_s)
        self._keep: list[Any] = []  # Basilisk objects referenced only from C++

        sim = SimulationBaseClass.SimBaseClass()
        process = sim.CreateNewProcess("aocs")
        step_ns = macros.sec2nano(sim_spec.dt_s)
        process.addTask(sim.CreateNewTask("dynamics", step_ns))
        process.addTask(sim.CreateNewTask("control", step_ns))
        process.addTask(sim.CreateNewTask("rcs", macros.sec2nano(th_spec.cycle_s)))

        inertia = np.asarray(sc_spec.inertia_kg_m2, dtype=float)
        hub = spacecraft.Spacecraft()
        hub.ModelTag = "spacecraft"
        hub.hub.mHub = float(sc_spec.mass_kg)
        hub.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
        hub.hub.IHubPntBc_B = inertia.tolist()
        q = np.asarray(sc_spec.initial_quaternion, dtype=float)  # scalar last
        sigma0 = RigidBodyKinematics.EP2MRP([q[3], q[0], q[1], q[2]])
        hub.hub.sigma_BNInit = [[float(s)] for s in sigma0]
        hub.hub.omega_BN_BInit = [[float(w)] for w in sc_spec.initial_rate_rad_s]
        sim.AddModelToTask("dynamics", hub, 1)

        factory = simIncludeRW.rwFactory()
        for i in range(rw_spec.count):
            factory.create(
                "custom",
                [float(a) for a in rw_spec.axes[:, i]],
                Omega=float(rw_spec.initial_speed_rad_s[i]) * _RPM_PER_RAD_S,
                Omega_max=float(rw_spec.speed_limit_rad_s) * _RPM_PER_RAD_S,
                u_max=float(rw_spec.torque_limit_Nm),
                Js=float(rw_spec.inertia_kg_m2),
                useRWfriction=True,
                fCoulomb=float(rw_spec.coulomb_friction_Nm),
                cViscous=float(rw_spec.viscous_friction_Nm),
                betaStatic=-1.0,
                useMaxTorque=True,
            )
        wheels = reactionWheelStateEffector.ReactionWheelStateEffector()
        factory.addToSpacecraft("wheels", wheels, hub)
        sim.AddModelToTask("dynamics", wheels, 2)

        th_factory = simIncludeThruster.thrusterFactory()
        geometry = zip(
            th_spec.positions_m, th_spec.force_directions, th_spec.max_thrust_N, strict=True
        )
        for r, f, f_max in geometry:
            th_factory.create(
                "MOOG_Monarc_1",
                [float(v) for v in r],
                [float(v) for v in f],
                MaxThrust=float(f_max),
            )
        thrusters = thrusterDynamicEffector.ThrusterDynamicEffector()
        th_factory.addToSpacecraft("thrusters", thrusters, hub)
        sim.AddModelToTask("dynamics", thrusters, 3)

        disturbance = extForceTorque.ExtForceTorque()
        disturbance.ModelTag = "disturbance"
        disturbance.extTorquePntB_B = [[float(t)] for t in sc_spec.disturbance_torque_Nm]
        hub.addDynamicEffector(disturbance)
        sim.AddModelToTask("dynamics", disturbance, 4)

        nav = simpleNav.SimpleNav()
        nav.ModelTag = "nav"
        nav.scStateInMsg.subscribeTo(hub.scStateOutMsg)
        sim.AddModelToTask("dynamics", nav, 5)

        # flight software: hold the initial attitude
        reference = inertial3D.inertial3D()
        reference.ModelTag = "reference"
        reference.sigma_R0N = [float(s) for s in sigma0]
        error = attTrackingError.attTrackingError()
        error.ModelTag = "error"
        error.attRefInMsg.subscribeTo(reference.attRefOutMsg)
        error.attNavInMsg.subscribeTo(nav.attOutMsg)

        vehicle = messaging.VehicleConfigMsgPayload()
        vehicle.ISCPntB_B = inertia.flatten().tolist()
        vehicle_msg = messaging.VehicleConfigMsg().write(vehicle)
        rw_config = factory.getConfigMessage()
        th_config = th_factory.getConfigMessage()

        j_mean = float(np.trace(inertia)) / 3.0
        w_n = float(case.controller.crossover_rad_s)
        control = mrpFeedback.mrpFeedback()
        control.ModelTag = "control"
        # J θ̈ = -K σ - P ω with σ ≈ θ / 4: ω_n² = K / (4 J), 2 ζ ω_n = P / J
        control.K = 4.0 * j_mean * w_n**2
        control.P = 2.0 * _DAMPING * w_n * j_mean
        control.Ki = -1.0  # no integral term
        control.guidInMsg.subscribeTo(error.attGuidOutMsg)
        control.vehConfigInMsg.subscribeTo(vehicle_msg)
        control.rwParamsInMsg.subscribeTo(rw_config)
        control.rwSpeedsInMsg.subscribeTo(wheels.rwSpeedOutMsg)

        wheel_torque = rwMotorTorque.rwMotorTorque()
        wheel_torque.ModelTag = "wheel_torque"
        wheel_torque.controlAxes_B = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        wheel_torque.vehControlInMsg.subscribeTo(control.cmdTorqueOutMsg)
        wheel_torque.rwParamsInMsg.subscribeTo(rw_config)
        wheels.rwMotorCmdInMsg.subscribeTo(wheel_torque.rwMotorTorqueOutMsg)

        mapping = thrForceMapping.thrForceMapping()
        mapping.ModelTag = "thruster_mapping"
        mapping.controlAxes_B = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        mapping.thrForceSign = 1
        mapping.cmdTorqueInMsg.subscribeTo(control.cmdTorqueOutMsg)
        mapping.thrConfigInMsg.subscribeTo(th_config)
        mapping.vehConfigInMsg.subscribeTo(vehicle_msg)
        firing = thrFiringSchmitt.thrFiringSchmitt()
        firing.ModelTag = "thruster_firing"
        firing.thrMinFireTime = float(th_spec.on_time_quantum_s)
        firing.level_on = 0.75
        firing.level_off = 0.25
        firing.baseThrustState = 0
        firing.thrConfInMsg.subscribeTo(th_config)
        firing.thrForceInMsg.subscribeTo(mapping.thrForceCmdOutMsg)
        thrusters.cmdsInMsg.subscribeTo(firing.onTimeOutMsg)

        for priority, model in enumerate((reference, error, control, wheel_torque)):
            sim.AddModelToTask("control", model, 10 - priority)
        sim.AddModelToTask("rcs", mapping, 2)
        sim.AddModelToTask("rcs", firing, 1)

        self._keep += [vehicle_msg, rw_config, th_config, factory, th_factory]
        self.sim, self.spacecraft, self.wheels, self.thrusters = sim, hub, wheels, thrusters
        self._state_recorder = hub.scStateOutMsg.recorder(self._stop_ns)
        sim.AddModelToTask("dynamics", self._state_recorder)
        self._ran = False

    def run(self) -> float:
        """Initialise and run the simulation to its end; return the run's wall time, s.

        The wall time is that of ``ExecuteSimulation``, after initialisation, as this
        package's ``RunResult.wall_s`` is its kernel's.

        Returns
        -------
        float
            Wall-clock seconds of the run.
        """
        if self._ran:
            raise RuntimeError("a BasiliskRun runs once: build a new one")
        self._ran = True
        self.sim.InitializeSimulation()
        self.sim.ConfigureStopTime(self._stop_ns)
        t0 = time.perf_counter()
        self.sim.ExecuteSimulation()
        return time.perf_counter() - t0

    def final_state(self) -> dict[str, np.ndarray]:
        """The hub's last recorded MRP attitude and rate, and the wheel speeds.

        Returns
        -------
        dict
            ``sigma_BN`` (3,), ``omega_BN_B`` (3,) rad/s, ``wheel_speed`` (4,) rad/s.
        """
        rec = self._state_recorder
        speeds = np.asarray(self.wheels.rwSpeedOutMsg.read().wheelSpeeds)[: self.case.wheels.count]
        return {
            "sigma_BN": np.asarray(rec.sigma_BN)[-1],
            "omega_BN_B": np.asarray(rec.omega_BN_B)[-1],
            "wheel_speed": speeds,
        }


def basilisk_run_wall_s(case: StudyCase | None = None) -> float:
    """Wall time of one Basilisk reference run of the scenario's length, s.

    Parameters
    ----------
    case : StudyCase, optional
        The study case (the shipped one when omitted).

    Returns
    -------
    float
        Seconds of ``ExecuteSimulation``.

    Raises
    ------
    ImportError
        If Basilisk is not installed.
    """
    return BasiliskRun(case).run()
