"""The race graph, described once: which nodes with which parameters, for `hybrid-race` and `ros2 launch`.

``RACE_OPTIONS`` lists the choices a user has (track, planner, weight, schedule, scenario, ...), with their
defaults and help; hybrid-race turns them into command-line options and launch/race.launch.py into launch
arguments. ``race_graph(options)`` gives the nodes (console script, parameters, remaps) for one choice.
Planner, game and prediction settings are not repeated here: every node reads its config/<node>.yaml,
and only what the user chose (and the lockstep waits of a simulated race) is set on top. Empty values
mean "the node's own default" (e.g. ``w_strat`` '' = planner.w_strat of config/sampling_planner.yaml).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hybrid_planner_ros.sim.config import load_sim_config, opponents_prediction_overrides
from hybrid_planner_ros.sim.episodes import scenario_ego_p_vel
from hybrid_planner_ros.tools.launcher import NodeProcess


@dataclass(frozen=True)
class Option:
    """One choice of a race: name (a launch argument; ``--name-with-dashes`` on the command line), its
    default as text, the allowed values ('' = any) and help."""

    name: str
    default: str
    help: str
    choices: tuple[str, ...] = ()


FLAG_CHOICES = ("true", "false")  # a yes/no option: a --flag on the command line

RACE_OPTIONS: tuple[Option, ...] = (
    Option("track", "YasMarina", "vendored track name or centre-line CSV path"),
    Option("raceline_csv", "", "race-line CSV for a CSV track ('' = the computed safe line)"),
    Option(
        "planner",
        "hybrid",
        "the ego's planner: 'hybrid' or 'baseline' (w_strat = 0, the opponents' planner settings and prediction, as the studies' baseline)",
        ("hybrid", "baseline"),
    ),
    Option("w_strat", "", "weight of J_strat (with the schedule its peak); '' = planner.w_strat of config/sampling_planner.yaml"),
    Option("schedule", "", "situation-aware weight 'on' or 'off'; '' = schedule.enabled of config/sampling_planner.yaml", ("", "on", "off")),
    Option("scenario", "T1", "T1, T5 or random", ("T1", "T5", "random")),
    Option("episode_index", "0", "with scenario random: which episode of the set"),
    Option("seed", "0", "episode seed"),
    Option("duration", "0", "episode length [s]; 0 = the scenario's"),
    Option("ego_p_vel", "", "ego speed scale when the IRP carries none; '' = the scenario's"),
    Option("model", "", "game model file; '' = models/game_model.pt"),
    Option("raceline_irp", "false", "hybrid ego with the race line as IRP (no model)", FLAG_CHOICES),
    Option("controller", "false", "drive the ego through the tracking_controller node (AckermannDriveStamped on ego/drive)", FLAG_CHOICES),
    Option("record", "true", "record a bag", FLAG_CHOICES),
    Option("bag", "", "bag folder to record into ('' = the recorder's default)"),
    Option("topics", "", "comma-separated topics to record ('' = every topic)"),
    Option("summary_file", "", "write the episode's summary JSON here ('' = do not)"),
    Option("namespace", "", "namespace of every node ('' = none); /clock stays global"),
    Option("params_file", "", "a ROS 2 parameter file given to every node after its config/<node>.yaml"),
)
OPTION_NAMES = tuple(o.name for o in RACE_OPTIONS)


def default_options() -> dict[str, str]:
    return {o.name: o.default for o in RACE_OPTIONS}


def check_options(options: dict[str, str]) -> dict[str, str]:
    """All options with defaults filled in; ValueError naming an unknown option or a value not allowed."""
    unknown = sorted(set(options) - set(OPTION_NAMES))
    if unknown:
        raise ValueError(f"unknown race options {unknown}; known: {', '.join(OPTION_NAMES)}")
    values = {**default_options(), **{k: str(v) for k, v in options.items()}}
    for option in RACE_OPTIONS:
        if option.choices and values[option.name] not in option.choices:
            raise ValueError(f"{option.name} must be one of {list(option.choices)}, got {values[option.name]!r}")
    for name in ("w_strat", "ego_p_vel", "duration"):
        if values[name] != "":
            try:
                number = float(values[name])
            except ValueError:
                raise ValueError(f"{name} must be a number, got {values[name]!r}") from None
            if not number >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {number}")
    for name in ("episode_index", "seed"):
        if not values[name].lstrip("-").isdigit():
            raise ValueError(f"{name} must be an integer, got {values[name]!r}")
    return values


MANAGED_NODES = ("opponent_prediction", "irp_inference", "sampling_planner")  # in the order they are brought up


def race_graph(options: dict[str, str]) -> list[NodeProcess]:
    """The nodes of one race (module doc): track_server, recorder (with record), opponent_prediction,
    irp_inference, sampling_planner (the ego, on ego/trajectory), tracking_controller (with controller) and
    the simulator, which owns /clock."""
    o = check_options(options)
    sim_config = load_sim_config()
    hybrid = o["planner"] == "hybrid"
    raceline_only = not hybrid or o["raceline_irp"] == "true"
    sim_time = {"use_sim_time": True}
    track = {"track": o["track"], **({"raceline_csv": o["raceline_csv"]} if o["raceline_csv"] else {})}
    planner: dict = {**sim_time, "mode": o["planner"], "wait_for_predictions_s": 1.0, "wait_for_irp_s": 1.0 if hybrid else 0.0}
    if o["w_strat"]:
        planner["planner.w_strat"] = float(o["w_strat"])
    if o["schedule"]:
        planner["schedule.enabled"] = o["schedule"] == "on"
    prediction: dict = dict(sim_time)
    if not hybrid:  # the studies' baseline row: the published planner the simulated opponents drive, and their prediction
        planner.update({f"planner.{key}": value for key, value in sim_config.opponent_planner})
        prediction.update({f"prediction.{key}": value for key, value in opponents_prediction_overrides(sim_config).items()})
    # the scenario's ego speed scale (T1 runs the ego at 0.9 v_ref so the opponent closes in)
    planner["p_vel"] = float(o["ego_p_vel"]) if o["ego_p_vel"] else scenario_ego_p_vel(o["scenario"])
    # Solve theta* at the simulator's replanning instants (the IRP is still published at 20 Hz): the warm
    # starts, and so the guidance, are those of the core simulator the evaluation ran (docs/simulator.md).
    irp: dict = {
        **sim_time,
        "sync_state": True,
        "wait_for_opponents_s": 1.0,
        "raceline_only": raceline_only,
        "solve_period_s": sim_config.replan_period_s,
    }
    if not raceline_only and o["model"]:
        irp["model_file"] = o["model"]
    simulator = {
        **track,
        "scenario": o["scenario"],
        "episode_index": int(o["episode_index"]),
        "seed": int(o["seed"]),
        "duration_s": float(o["duration"]),
        "wait_for_topics": "irp,strategy,predictions",
    }
    # The simulator waits for the subscriptions to its own topics, when recording for the recorder's to every
    # recorded topic that has a publisher once the managed nodes are up, and for the managed nodes' reports that
    # their publishers have matched (prediction and IRP to the planner, every node to the recorder): a first
    # message lost there breaks determinism.
    if o["record"] == "true":
        simulator["wait_for_subscriber"] = "recorder"
        if o["topics"]:  # none: every topic, the simulator's default (an empty value is no ROS argument)
            simulator["wait_for_subscriber_topics"] = o["topics"]
    if o["summary_file"]:
        simulator["summary_file"] = o["summary_file"]
    if o["controller"] != "true":
        # The ego is planned at the replanning instants only, the states the simulator uses a trajectory of (half the
        # plans at 20 Hz states and 0.1 s replanning); between them the simulator steps on the IRP node's answer,
        # whose warm start carries over from state to state. The controller follows every state's trajectory.
        planner["plan_period_s"] = sim_config.replan_period_s
        simulator["wait_between_replans"] = "strategy"
    nodes = [NodeProcess("track_server", track)]
    if o["record"] == "true":
        topics = [t.strip() for t in o["topics"].split(",") if t.strip()]
        nodes.append(NodeProcess("recorder", {**sim_time, **({"output": o["bag"]} if o["bag"] else {}), **({"topics": topics} if topics else {})}))
    # The managed nodes start unconfigured; the simulator configures and activates them (lifecycle services)
    # before its first step, as a team's lifecycle manager would.
    managed = {"autostart": False}
    simulator["manage_nodes"] = ",".join(MANAGED_NODES)
    nodes += [
        NodeProcess("opponent_prediction", {**prediction, **managed}),
        NodeProcess("irp_inference", {**irp, **managed}),
        NodeProcess("sampling_planner", {**planner, **managed}, remaps={"trajectory": "ego/trajectory", "trajectory_path": "ego/trajectory_path"}),
        NodeProcess("simulator", simulator),
    ]
    if o["controller"] == "true":
        # Planner -> controller -> simulator, as on a car: the simulator applies the controller's commands.
        simulator["ego_control"] = "drive"
        # It waits for the trajectory planned from each state as long as the planner may wait for its inputs.
        nodes.insert(-1, NodeProcess("tracking_controller", {**sim_time, "agent_id": "ego", "wait_for_trajectory_s": 1.5}))
    params_file = o["params_file"]
    if params_file and not Path(params_file).is_file():
        raise ValueError(f"params_file not found: {params_file}")
    return [
        NodeProcess(n.executable, n.parameters, n.remaps, namespace=o["namespace"], params_files=(params_file,) if params_file else ()) for n in nodes
    ]
