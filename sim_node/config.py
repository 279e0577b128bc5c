# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The simulator's parameters and the configuration they build (no rclpy).

``PARAMETERS`` is the one list of the simulator's parameters (name, type, default, unit,
range, read-only): ``sim_node.node`` declares them, docs/simulator.md shows
``PARAMETERS.markdown_table()`` and ``config/paper.yaml`` repeats the defaults (both are
checked by tests). Ranges, choices and array lengths live in the specs only; ``build``
makes a :class:`SimConfig` of the components' own config objects, which check their own
consistency, and :class:`Timing` and :class:`SimConfig` add the cross-field rules.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Optional

from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine
from visionpf_ros.core.geometry.mount import (MOUNT_PARAMETERS, CameraExtrinsics,
                                              GroundProjection, VirtualCamera, mount_specs)
from visionpf_ros.core.parameters import ParameterError, ParameterSet, ParamSpec, pick
from visionpf_ros.core.geometry.path import Path
from visionpf_ros.core.scenario import ROBOT_NAMES, SCENARIO_PARAMETERS

from .physics import PhysicsParams
from .render import ENCODINGS, FloorAppearance
from .world import (PROCEDURAL_FLOORS, CameraEffects, Floor, RobotStart, Tape, World,
                    WorldError, load_world)

NS_PER_S = 1_000_000_000
TIMING_MODES = ("realtime", "lockstep")


def seconds_to_ns(seconds: float) -> int:
    """Whole nanoseconds: sim time is counted in integers, never accumulated floats."""
    return int(round(seconds * NS_PER_S))


@dataclass(frozen=True)
class Timing:
    """Clocks of the simulation (docs/interfaces.md): periods and waits [s]."""

    mode: str  # realtime | lockstep
    rate_factor: float  # realtime: sim s per wall s
    wait_for_features: bool  # lockstep: wait for /line_features stamped like each image
    lockstep_timeout: float  # lockstep: wall s per wait
    duration: float  # sim s; 0 = forever
    control_period: float
    odom_period: float
    image_period: float
    torque_timeout: float  # sim s without a valid torque before the motors go to zero

    def __post_init__(self) -> None:
        control = self.control_ns
        for name in ("odom_period", "image_period"):
            if seconds_to_ns(getattr(self, name)) % control:
                raise ParameterError(name, f"{getattr(self, name)} s must be a whole multiple of "
                                           f"control_period ({self.control_period} s)")

    @property
    def control_ns(self) -> int:
        return seconds_to_ns(self.control_period)

    @property
    def odom_ns(self) -> int:
        return seconds_to_ns(self.odom_period)

    @property
    def image_ns(self) -> int:
        return seconds_to_ns(self.image_period)

    @property
    def realtime_period(self) -> float:
        """Wall seconds per control period in realtime mode."""
        return self.control_ns / NS_PER_S / self.rate_factor

    @property
    def duration_ns(self) -> int:
        return seconds_to_ns(self.duration)

    @property
    def torque_timeout_ns(self) -> int:
        return seconds_to_ns(self.torque_timeout)


@dataclass(frozen=True)
class StartState:
    """The robot's start in the world: position [m], yaw [rad], forward speed [m/s]."""

    x: float
    y: float
    yaw: float
    speed: float


@dataclass(frozen=True)
class SimConfig:
    """Everything the simulator's parameters describe."""

    timing: Timing
    physics: PhysicsParams
    start: StartState
    odom_wheel_speed_noise: float  # [rad/s] std per wheel
    seed: int  # odometry noise; the floor's seed is in appearance
    line: GroundLine
    path: Optional[Path]  # the tape when path_type is not "line" (then ``line`` is unused)
    intrinsics: CameraIntrinsics
    mount: CameraMount
    appearance: FloorAppearance
    encoding: str
    extrinsics: CameraExtrinsics = field(default_factory=CameraExtrinsics)  # the true mount
    virtual: VirtualCamera = field(default_factory=VirtualCamera)  # ground truth, tilted mounts
    world: Optional[World] = None  # world_file's world (its first tape is line / path)

    def __post_init__(self) -> None:
        if not self.extrinsics.is_downward:
            try:
                GroundProjection(self.extrinsics, self.intrinsics).visible_ground_range()
            except ValueError as exc:
                raise ParameterError("camera_pitch", str(exc)) from None
        step = seconds_to_ns(self.physics.physics_dt)
        if abs(self.physics.physics_dt * NS_PER_S - step) > 1e-3 or self.timing.control_ns % step:
            raise ParameterError("physics_dt", f"{self.physics.physics_dt} s must divide "
                                               f"control_period ({self.timing.control_period} s) "
                                               "in whole nanoseconds")

    @property
    def truth_mount(self) -> CameraMount:
        """
        Return the camera whose features are the ground truth.

        The real one for the paper's downward camera (today's echo), else the virtual
        downward camera over the robot's centre (independent of the mount).
        """
        return self.mount if self.extrinsics.is_downward else self.virtual.mount

    @property
    def steps_per_period(self) -> int:
        """Return the number of pymunk steps per control period."""
        return self.timing.control_ns // seconds_to_ns(self.physics.physics_dt)


def _luma(rgb: tuple[float, ...]) -> float:
    """Grey level of an (R, G, B) colour (ITU-R BT.601), what mono8 shows."""
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


def world_overrides(world: World) -> dict[str, Any]:
    """
    Return the simulator parameters a world sets (they win over the parameter file's).

    The first tape (line_*, tape_width, tape_color_rgb; a path tape replaces path_*), the
    uniform floor's look (floor_*), the camera's noise, blur and distortion and the first
    robot's start (start_x, start_y, start_yaw).
    """
    tape, floor, effects, robot = (world.main_tape, world.floor, world.camera_effects,
                                   world.robots[0])
    out: dict[str, Any] = {"tape_width": tape.width, "tape_color_rgb": list(tape.colour),
                           "floor_color_rgb": list(floor.colour),
                           "noise_sigma": effects.noise_sigma, "blur_sigma": effects.blur_sigma,
                           "distortion": list(effects.distortion), "start_x": robot.x,
                           "start_y": robot.y, "start_yaw": robot.yaw}
    if tape.line is not None:
        a, b, direction = tape.line_parameters
        out.update(path_type="line", line_a=a, line_b=b, line_direction=direction)
    if floor.type == "uniform":
        out.update(floor_contrast=floor.contrast, texture_scale=floor.texture_scale,
                   tile_size=floor.tile_size)
    return out


def _world_of_parameters(v: Mapping[str, Any]) -> World:
    """The world the parameters describe (one tape, a uniform floor), to change its floor."""
    scenario = SCENARIO_PARAMETERS.builder(pick(v, SCENARIO_PARAMETERS.names))
    tape = Tape("tape", scenario.line if scenario.path is None else None, scenario.path,
                v["tape_width"], tuple(v["tape_color_rgb"]),
                line_parameters=(v["line_a"], v["line_b"], v["line_direction"]))
    effects = CameraEffects(v["noise_sigma"], blur_sigma=v["blur_sigma"],
                            distortion=tuple(v["distortion"]))
    return World("", "parameters", Floor(), (tape,), camera_effects=effects,
                 robots=(RobotStart("robot1", v["start_x"], v["start_y"], v["start_yaw"]),))


def _build(v: Mapping[str, Any]) -> SimConfig:
    world = None
    if v["world_file"]:
        try:
            world = load_world(v["world_file"])
        except WorldError as exc:
            raise ParameterError("world_file", str(exc)) from None
        v = {**v, **world_overrides(world)}
        if world.main_tape.path is not None:
            v["path_type"] = "line"  # the path below replaces path_*: not built twice
    tape = tuple(v["tape_color_rgb"])
    floor = tuple(v["floor_color_rgb"])
    if v["floor_type"] and (world is not None or v["floor_type"] != "uniform"):
        world = replace(world or _world_of_parameters(v), floor=Floor(
            v["floor_type"], floor, v["floor_contrast"], v["texture_scale"], v["tile_size"],
            seed=v["seed"]))
    scenario = SCENARIO_PARAMETERS.builder(pick(v, SCENARIO_PARAMETERS.names))
    camera = MOUNT_PARAMETERS.builder(pick(v, MOUNT_PARAMETERS.names))
    return SimConfig(
        timing=Timing(v["timing_mode"], v["rate_factor"], v["lockstep_wait_for_features"],
                      v["lockstep_timeout"], v["duration"], v["control_period"], v["odom_period"],
                      v["image_period"], v["torque_timeout"]),
        physics=PhysicsParams(scenario.robot, v["torque_limit"], v["lateral_force_limit"],
                              v["physics_dt"]),
        start=StartState(scenario.start_x, scenario.start_y, scenario.start_yaw,
                         scenario.start_speed),
        odom_wheel_speed_noise=v["odom_wheel_speed_noise"],
        seed=v["seed"],
        line=scenario.line,
        path=scenario.path if world is None or world.main_tape.path is None
        else world.main_tape.path,
        intrinsics=CameraIntrinsics(v["image_width"], v["image_height"], v["fx"], v["fy"],
                                    v["cx"], v["cy"], tuple(v["distortion"])),
        mount=camera.mount,
        appearance=FloorAppearance(
            tape_width=v["tape_width"], tape_intensity=_luma(tape), tape_color_rgb=tape,
            floor_intensity=_luma(floor), floor_color_rgb=floor,
            floor_contrast=v["floor_contrast"], texture_scale=v["texture_scale"],
            tile_size=v["tile_size"], noise_sigma=v["noise_sigma"], blur_sigma=v["blur_sigma"],
            brightness_gradient=v["brightness_gradient"], seed=v["seed"],
            sky_color_rgb=tuple(v["sky_color_rgb"])),
        encoding=v["encoding"],
        extrinsics=camera.extrinsics,
        virtual=camera.virtual,
        world=world)


# Defaults are the paper's scenario; those of the components come from their dataclasses;
# the robot, the tape and the start are core.scenario's, the camera mount geometry.mount's.
_PHYSICS, _LOOK = PhysicsParams(), FloorAppearance()


def _live(name: str, default: Any, description: str, unit: str = "", **kw: Any) -> ParamSpec:
    """Make a parameter that ``ros2 param set`` changes during a run."""
    return ParamSpec(name, default, description, unit, **kw)


def _fixed(name: str, default: Any, description: str, unit: str = "", **kw: Any) -> ParamSpec:
    """Make a parameter fixed for a run (read-only: set it at start-up)."""
    return ParamSpec(name, default, description, unit, read_only=True, **kw)


PARAMETERS: ParameterSet[SimConfig] = ParameterSet((
    # timing
    _fixed("timing_mode", "realtime", "realtime (wall clock x rate_factor) or lockstep "
           "(docs/interfaces.md)", choices=TIMING_MODES),
    _live("rate_factor", 1.0, "realtime mode: sim seconds per wall second", low=0.01, high=1000.0),
    _live("lockstep_wait_for_features", True,
          "lockstep: wait for /line_features stamped like each image"),
    _live("lockstep_timeout", 1.0, "lockstep: wall seconds to wait for features or torques "
          "before going on", "s", low=0.001, high=60.0),
    _live("duration", 0.0, "sim seconds after which the sim stops advancing; 0 = forever", "s",
          low=0.0, high=1.0e6),
    _fixed("control_period", 0.01, "T_control: lockstep period, /clock step", "s",
           low=0.0005, high=1.0),
    _fixed("odom_period", 0.02, "T_s: /odom and ground-truth pose period (multiple of "
           "control_period)", "s", low=0.0005, high=10.0),
    _fixed("image_period", 0.1, "T_im: camera period (multiple of control_period)", "s",
           low=0.0005, high=10.0),
    _fixed("physics_dt", _PHYSICS.physics_dt, "pymunk step (divides control_period)", "s",
           low=1.0e-5, high=0.1),
    # robot
    *SCENARIO_PARAMETERS.select(*ROBOT_NAMES),
    _live("torque_limit", _PHYSICS.torque_limit, "per wheel: applied torques saturate here",
          "N m", low=1.0e-3, high=1.0e4),
    _live("torque_timeout", 0.2, "sim seconds without a valid /wheel_torques before the motors "
          "go to zero", "s", low=0.0, high=1.0e3),
    _live("lateral_force_limit", _PHYSICS.lateral_force_limit, "side friction of the wheels "
          "(slip above it); 0 = ideal no-slip", "N", low=0.0, high=1.0e6),
    _live("odom_wheel_speed_noise", 0.0, "std of the Gaussian noise on each wheel speed in "
          "/odom", "rad/s", low=0.0, high=100.0),
    _fixed("seed", 0, "seed of every random draw (odometry noise, floor texture, "
           "image noise)", low=0, high=2 ** 31 - 1),
    # scenario
    _fixed("world_file", "", "world file (docs/worlds.md): floor, tapes, light, camera "
           "effects, robots; it overrides the tape, floor, noise, blur, distortion and start "
           "parameters; '' = none", type="string"),
    _fixed("floor_type", "", "the floor: uniform (the texture below) or a procedural floor "
           "drawn from seed (docs/worlds.md); over the world's; '' = the world's (uniform "
           "without one)", choices=("", "uniform", *PROCEDURAL_FLOORS)),
    *SCENARIO_PARAMETERS.select(*(n for n in SCENARIO_PARAMETERS.names
                                  if n not in ROBOT_NAMES)),
    # camera
    _fixed("image_width", 640, "image width", "px", low=8, high=8192),
    _fixed("image_height", 480, "image height", "px", low=8, high=8192),
    _fixed("fx", 160.0, "focal length", "px", low=1.0, high=1.0e5),
    _fixed("fy", 160.0, "focal length", "px", low=1.0, high=1.0e5),
    _fixed("cx", 319.5, "principal point", "px", low=-1.0e5, high=1.0e5),
    _fixed("cy", 239.5, "principal point", "px", low=-1.0e5, high=1.0e5),
    _fixed("distortion", [0.0] * 5, "plumb_bob k1 k2 p1 p2 [k3]; [] = none", length=(0, 4, 5)),
    _fixed("encoding", "mono8", "image encoding", choices=ENCODINGS),
    *mount_specs("camera_height", "camera_d", "camera_phi", "camera_beta", "camera_pitch",
                 "camera_roll", "virtual_camera_height", read_only=True),
    # floor and image quality
    _fixed("tape_width", _LOOK.tape_width, "width of the tape", "m", low=0.001, high=10.0),
    _fixed("tape_color_rgb", [40.0, 40.0, 40.0], "tape colour (R, G, B); mono8 uses its luma",
           low=0.0, high=255.0, length=(3,)),
    _fixed("floor_color_rgb", [170.0, 170.0, 170.0], "mean floor colour (R, G, B); mono8 uses "
           "its luma", low=0.0, high=255.0, length=(3,)),
    _fixed("sky_color_rgb", list(_LOOK.sky_color_rgb), "tilted mounts: colour above the "
           "horizon (R, G, B)", low=0.0, high=255.0, length=(3,)),
    _fixed("floor_contrast", _LOOK.floor_contrast, "std of the floor texture",
           "grey levels", low=0.0, high=255.0),
    _fixed("texture_scale", _LOOK.texture_scale, "size of the floor texture's blotches", "m",
           low=0.001, high=10.0),
    _fixed("tile_size", _LOOK.tile_size, "floor tiles with dark joints; 0 = none", "m",
           low=0.0, high=100.0),
    _fixed("noise_sigma", _LOOK.noise_sigma, "image noise std",
           "grey levels", low=0.0, high=255.0),
    _fixed("blur_sigma", _LOOK.blur_sigma, "Gaussian blur; 0 = none", "px", low=0.0, high=50.0),
    _fixed("brightness_gradient", _LOOK.brightness_gradient, "relative gain change from the "
           "image's left to right edge", low=-1.9, high=1.9),
), _build)
