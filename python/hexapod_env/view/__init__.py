"""See what the robot and the simulation did: Rerun recordings of robot logs, their MuJoCo
replays and simulated episodes (the ``viz`` extra, ``pip install ".[viz]"``).

``python -m hexapod_env.view LOG.jsonl`` turns a telemetry log of ``hexapod walk|replay
--log`` (``rust/hexapod-robot/src/log.rs``) into a recording::

    python -m hexapod_env.view walk.jsonl --save walk.rrd   # a file (the default: LOG.rrd)
    python -m hexapod_env.view walk.jsonl --spawn           # the native viewer
    python -m hexapod_env.view walk.jsonl --web             # the web viewer, until Ctrl-C
    python -m hexapod_env.view walk.jsonl --sim --save walk.rrd   # and its MuJoCo replay

``python -m hexapod_env.log_replay LOG --rerun FILE.rrd`` writes the same robot-and-replay
recording, and ``python -m train.evaluate --rerun`` one recording per controller and
scenario (``record_episode``). The time axis ``t`` is the log's (seconds since the port was
opened) or the episode's time.

Entity paths: the robot under ``robot/``, the simulation under ``sim/``, with the same paths
below, so the two show side by side in one recording. ``ROOT`` is either; a path is left out
where its source does not know it (a robot log has no body pose, contacts or rewards).

| path | what |
|---|---|
| ``ROOT/body`` | the body's pose in the world (the robot: standing, beside a replay) |
| ``ROOT/body/legs`` | the legs from the present positions, through the core's forward kinematics |
| ``ROOT/body/goal`` | the goal pose, a ghost |
| ``ROOT/body/feet`` | the feet (simulation: green where they touch the ground) |
| ``ROOT/trajectory`` | the path of the body (static) |
| ``ROOT/joint/{LF_coxa…RF_tibia}/goal``, ``…/present`` | goal and present position [ticks] |
| ``ROOT/load/{joint}`` | load [fraction of the stall torque, signed] |
| ``ROOT/voltage/{joint}``, ``ROOT/temperature/{joint}`` | [V], [°C] |
| ``ROOT/cpg/phase/{LF…RF}`` | the CPG phase θ of each leg [rad, 0 … 2π] |
| ``ROOT/gait`` | the gait (index in ``gait_names()``: wave, tetrapod, rice, tripod; 4: four-leg); |
|  | ``ROOT/gait/switch`` the switches as text |
| ``ROOT/command/step_size/{leg}``, ``…/step_height/{leg}`` [m], ``…/direction`` [rad], |
|  | ``…/turn``, ``…/frequency`` [Hz]: the CPG command; its posture: ``…/body_height`` [m], |
|  | ``…/body_shift/{x,y}``, ``…/foot_radial/{leg}``, ``…/foot_tangential/{leg}`` [m] |
| ``ROOT/velocity/{vx,vy,yaw}/command``, ``…/measured`` | task command against the measured |
|  | velocity [m/s, rad/s] (the robot: the task command of a policy only) |
| ``ROOT/clamped`` | joints clamped per cycle, and the clamped joints as text when they change |
| ``ROOT/missed`` | servo reads without a reply per cycle |
| ``ROOT/contact/{leg}`` | foot contact (1) or not (0) |
| ``ROOT/reward/{velocity,yaw,energy,stability,fall}``, ``…/total`` | the reward terms |
| ``ROOT/events`` | the log's events (``start``, ``fault``, ``watchdog``, ``stop``, …), a text log |

A log line that cannot be read (not JSON, e.g. a truncated last line; a field missing) is
left out and reported with its line number on stderr; the rest is converted.
"""

# The modules: run (Run, what a recording is written from), log (a telemetry log's robot
# side), sim (a log's MuJoCo replay, a simulated episode), recording (Rerun: the stream, its
# layout, the entity paths), cli (the command and the recordings of a log and an episode).

from hexapod_env.envs.batch import LEGS
from hexapod_env.view.cli import main, record_episode, record_log
from hexapod_env.view.log import robot_run
from hexapod_env.view.recording import (
    APPLICATION_ID,
    TIMELINE,
    default_blueprint,
    leg_points,
    open_recording,
    write_run,
)
from hexapod_env.view.run import JOINT_NAMES, JOINTS, REWARD_TERMS, Run, command_arrays
from hexapod_env.view.sim import EpisodeRecorder, replay_run

__all__ = [
    "APPLICATION_ID",
    "JOINTS",
    "JOINT_NAMES",
    "LEGS",
    "REWARD_TERMS",
    "TIMELINE",
    "EpisodeRecorder",
    "Run",
    "command_arrays",
    "default_blueprint",
    "leg_points",
    "main",
    "open_recording",
    "record_episode",
    "record_log",
    "replay_run",
    "robot_run",
    "write_run",
]
