"""Every executable with values it must refuse and values it must accept: the one table behind
``test_bad_input.py`` and the parameter section of ``docs/design.md``.

A refused value: exit code 2, no traceback, and a line of output that names the parameter or argument (``names``)
and, where given, the value (``shows``). An accepted value: the process starts (it is still running after a
while, or it finishes with exit code 0); a node is then stopped with SIGTERM and must exit 0.

``{tmp}`` in an argument is a fresh folder of the test, ``{port}``, ``{port2}`` and ``{port3}`` free UDP ports, ``{text}`` a
file that is not a checkpoint, ``{bag}`` a rosbag2 bag of ten LaserScan messages written for the case, ``{key}`` a
MAVLink signing key file (mode 0600), ``{key_0644}`` one that others may read and ``{key_short}`` one of 16 bytes. ``core`` cases run in every ``./deltanav test``; the others are marked slow.

Regenerate the docs section with ``python tests/bad_input_table.py --write-docs``.
"""

from __future__ import annotations

import importlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path

NODE_EXECUTABLES = {  # executable -> package (its <package>.parameters.NODES describes the parameters)
    "sim_node": "uav_sim",
    "delta_node": "lidar_delta",
    "bridge_node": "offboard_bridge",
    "policy_node": "ppo_gru_agent",
    "trainer_node": "ppo_gru_agent",
}
CLI_EXECUTABLES = {  # what the README names -> how it is run (a workspace executable or a module)
    "train": ("ppo_gru_agent", "train"),
    "evaluate": ("ppo_gru_agent", "evaluate"),
    "compare": ("ppo_gru_agent", "compare"),
    "export_onnx": ("ppo_gru_agent", "export_onnx"),
    "record": ("uav_bringup", "record"),
    "replay": ("uav_bringup", "replay"),
    "up": ("-m", "uav_bringup.supervisor"),
    "bench": ("script", "bench/run.py"),
    "demo": ("-m", "uav_bringup.demo"),
}


@dataclass(frozen=True)
class Case:
    exe: str
    args: tuple[str, ...]
    names: str = ""
    """Refused: the text the error line must contain (the parameter or argument)."""
    shows: str = ""
    """Refused: the value the error line must contain too."""
    valid: bool = False
    kind: str = ""
    """Refused: which kind of bad value (wrong type, out of range, NaN, empty, unknown choice, no file, ...)."""
    core: bool = False
    ready: str = ""
    """Accepted: a regex of the output that says the process started (else: still running after a few seconds)."""

    @property
    def node(self) -> bool:
        return self.exe in NODE_EXECUTABLES

    def id(self) -> str:
        return f"{self.exe}:{' '.join(self.args)}"


def bad(exe, *args, names, shows="", kind, core=False):
    return Case(exe, tuple(args), names=names, shows=shows, kind=kind, core=core)


def good(exe, *args, core=False, ready=""):
    return Case(exe, tuple(args), valid=True, core=core, ready=ready)


def p(*assignments):
    """``--ros-args -p a:=1 -p b:=2``."""
    out = ["--ros-args"]
    for a in assignments:
        out += ["-p", a]
    return tuple(out)


def key_open_to_others(exe, parameter, core=False):
    """A signing key file that others may read (``{key_0644}``) given as ``parameter``: refused, as MAVLink's
    signing keys must be owner-only."""
    return bad(
        exe, *p(f"{parameter}:={{key_0644}}"), names=parameter, shows="0644", kind="key file open to others", core=core
    )


SIM_PORTS = p("mavlink_local_port:={port}", "mavlink_remote_port:={port2}", "mavlink_gcs_local_port:={port3}")
"""Free ports for both links: sims started side by side would all bind the ground-station default 18570."""
BRIDGE_URL = p("fcu_url:=udp://127.0.0.1:{port}@127.0.0.1:{port2}")

CASES: list[Case] = [
    # ------------------------------------------------------------------------------------------------ nodes
    bad("sim_node", *p("lidar_noise_std:=-1.0"), names="lidar_noise_std", shows="-1.0", kind="out of range", core=True),
    bad("sim_node", *p("world:=moon"), names="world", shows="moon", kind="unknown choice", core=True),
    bad("sim_node", *p("seed:=abc"), names="seed", shows="abc", kind="wrong type", core=True),
    bad("sim_node", *p("obstacle_fraction:=.nan"), names="obstacle_fraction", shows="nan", kind="NaN"),
    bad("sim_node", *p("layout:=3", "world:=tunnel"), names="layout", shows="3", kind="out of range for the world"),
    bad("sim_node", *p("clock_mode:=fast"), names="clock_mode", shows="fast", kind="unknown choice"),
    bad("sim_node", *p("frame_id:=''"), names="frame_id", kind="empty"),
    bad("sim_node", *p("mavlink_local_port:=70000"), names="mavlink_local_port", shows="70000", kind="out of range"),
    bad("sim_node", *p("stats_file:=/proc/version/stats.json"), names="stats_file", kind="folder is a file"),
    key_open_to_others("sim_node", "mavlink_signing_key_file", core=True),
    bad("sim_node", *p("mavlink_signing_key_file:={key_short}"), names="mavlink_signing_key_file", kind="not a key"),
    bad(
        "sim_node",
        *p("mavlink_signing_key_file:=/proc/version/uav.key"),
        names="mavlink_signing_key_file",
        kind="folder is a file",
    ),
    bad("sim_node", *p("ground_start:=maybe"), names="ground_start", shows="maybe", kind="wrong type"),
    bad("sim_node", *p("mavlink_system_id:=256"), names="mavlink_system_id", shows="256", kind="out of range"),
    good("sim_node", *SIM_PORTS, core=True, ready=r"sim_node: corridor"),
    good("sim_node", *SIM_PORTS, *p("mavlink_signing_key_file:={key}")[1:], ready=r"signing on"),
    good("sim_node", *SIM_PORTS, *p("mavlink_signing_key_file:={tmp}/new.key")[1:], ready=r"off until a SETUP_SIGNING"),
    good("sim_node", *SIM_PORTS, *p("ground_start:=true", "mavlink_system_id:=0")[1:], ready=r"sim_node: corridor"),
    bad("delta_node", *p("max_wait:=-5.0"), names="max_wait", shows="-5.0", kind="out of range", core=True),
    bad("delta_node", *p("num_beams:=0"), names="num_beams", shows="0", kind="out of range"),
    bad("delta_node", *p("range_max:=.inf"), names="range_max", shows="inf", kind="not finite"),
    bad("delta_node", *p("max_pose_age:=fast"), names="max_pose_age", shows="fast", kind="wrong type"),
    good("delta_node", *p("max_wait:=1"), core=True),
    bad("bridge_node", *p("fcu_url:=foo://x"), names="fcu_url", shows="foo://x", kind="unknown scheme", core=True),
    bad("bridge_node", *p("system_id:=0"), names="system_id", shows="0", kind="out of range"),
    bad("bridge_node", *p("mav_frame:=XYZ"), names="mav_frame", shows="XYZ", kind="unknown choice"),
    bad("bridge_node", *p("timesync_mode:=SOMETIMES"), names="timesync_mode", shows="SOMETIMES", kind="unknown choice"),
    bad("bridge_node", *p("thrust_scaling:=much"), names="thrust_scaling", shows="much", kind="wrong type"),
    bad("bridge_node", *p("min_voltage:=[.nan]"), names="min_voltage", shows="nan", kind="NaN"),
    bad("bridge_node", *p("frame_id:=''"), names="frame_id", kind="empty"),
    bad("bridge_node", *p("conn_timeout:=-1.0"), names="conn_timeout", shows="-1.0", kind="out of range"),
    key_open_to_others("bridge_node", "fcu_signing_key_file"),
    bad("bridge_node", *p("fcu_signing_key_file:={tmp}/none.key"), names="fcu_signing_key_file", kind="no file"),
    good("bridge_node", *BRIDGE_URL, core=True, ready=r"MAVROS emulation"),
    good("bridge_node", *BRIDGE_URL, *p("fcu_signing_key_file:={key}")[1:], ready=r"MAVLink signing on"),
    bad(
        "policy_node",
        *p("policy:=/nonexistent.safetensors"),
        names="policy",
        shows="/nonexistent.safetensors",
        kind="no file",
        core=True,
    ),
    bad("policy_node", *p("policy:={text}"), names="policy", kind="not a checkpoint"),
    bad("policy_node", *p("policy:=topic:foo"), names="policy", shows="topic:foo", kind="unknown variant"),
    bad("policy_node", *p("policy:=''"), names="policy", kind="empty"),
    bad("policy_node", *p("torch_threads:=0"), names="torch_threads", shows="0", kind="out of range"),
    bad("policy_node", *p("state_timeout:=.nan"), names="state_timeout", shows="nan", kind="NaN"),
    good("policy_node", core=True, ready=r"policy_node: "),
    bad("trainer_node", *p("total_steps:=-3"), names="total_steps", shows="-3", kind="out of range", core=True),
    bad("trainer_node", *p("variant:=gpt"), names="variant", shows="gpt", kind="unknown choice"),
    bad("trainer_node", *p("rollout_steps:=100"), names="rollout_steps", shows="100", kind="not a multiple of seq_len"),
    bad("trainer_node", *p("gamma:=1.5"), names="gamma", shows="1.5", kind="out of range"),
    bad("trainer_node", *p("namespaces:=['1bad']"), names="namespaces", shows="1bad", kind="not a namespace"),
    good("trainer_node", *p("out:={tmp}/trainer"), core=True, ready=r"trainer_node: gru_delta"),
    # ------------------------------------------------------------------------------------------------- CLIs
    bad(
        "evaluate",
        "--policy",
        "baseline",
        "--episodes",
        "-3",
        names="--episodes",
        shows="-3",
        kind="out of range",
        core=True,
    ),
    bad("evaluate", "--policy", "baseline", "--episodes", "many", names="--episodes", shows="many", kind="wrong type"),
    bad("evaluate", "--policy", "/nonexistent.safetensors", names="--policy", kind="no file", core=True),
    bad("evaluate", "--policy", "{text}", names="--policy", kind="not a checkpoint"),
    bad("evaluate", "--policy", "baseline", "--world", "moon", names="--world", shows="moon", kind="unknown choice"),
    bad(
        "evaluate",
        "--policy",
        "baseline",
        "--env-arg",
        "lidar_noise_std=-1",
        names="lidar_noise_std",
        shows="-1",
        kind="out of range",
    ),
    bad(
        "evaluate", "--policy", "baseline", "--json", "/proc/version/out.json", names="--json", kind="folder is a file"
    ),
    good("evaluate", "--policy", "baseline", "--episodes", "1", "--env-arg", "max_episode_steps=3", core=True),
    bad(
        "export_onnx",
        "--policy",
        "gru",
        "--out",
        "{tmp}/x.onnx",
        "--opset",
        "99",
        names="--opset",
        shows="99",
        kind="out of range",
        core=True,
    ),
    bad("export_onnx", "--policy", "baseline", "--out", "{tmp}/x.onnx", names="--policy", kind="not a checkpoint"),
    bad("export_onnx", "--policy", "gru", "--out", "{tmp}", names="--out", kind="a folder"),
    good("export_onnx", "--policy", "gru", "--out", "{tmp}/gru.onnx"),
    bad("train", "--total-steps", "-3", names="--total-steps", shows="-3", kind="out of range", core=True),
    bad("train", "--learning-rate", "nan", names="--learning-rate", shows="nan", kind="NaN"),
    bad("train", "--variant", "gpt", names="--variant", shows="gpt", kind="unknown choice"),
    bad("train", "--env-arg", "lidar_noise_std=-1", names="lidar_noise_std", shows="-1", kind="out of range"),
    bad("train", "--env-arg", "bogus=1", "--out", "{tmp}/train_bogus", names="bogus", kind="unknown env option"),
    bad("train", "--init-from", "/nonexistent.safetensors", names="--init-from", kind="no file"),
    bad("train", "--eval-seed", "5", names="--eval-seed", shows="5", kind="out of range"),
    good(
        "train",
        "--total-steps",
        "64",
        "--num-envs",
        "1",
        "--workers",
        "0",
        "--rollout-steps",
        "64",
        "--seq-len",
        "32",
        "--minibatch-sequences",
        "2",
        "--update-epochs",
        "1",
        "--eval-every",
        "0",
        "--eval-episodes",
        "1",
        "--env-arg",
        "max_episode_steps=5",
        "--no-tensorboard",
        "--no-progress",
        "--out",
        "{tmp}/train",
    ),
    bad("compare", "--total-steps", "0", names="--total-steps", shows="0", kind="out of range", core=True),
    bad("compare", "--test-episodes", "-3", names="--test-episodes", shows="-3", kind="out of range"),
    bad("compare", "--sets", "gpt", names="--sets", shows="gpt", kind="unknown choice"),
    good(
        "compare",
        "--sets",
        "gru",
        "--variant-seeds",
        "1",
        "--total-steps",
        "128",
        "--stages",
        "train",
        "--train-arg=--num-envs",
        "--train-arg=1",
        "--train-arg=--workers",
        "--train-arg=0",
        "--train-arg=--rollout-steps",
        "--train-arg=64",
        "--train-arg=--seq-len",
        "--train-arg=16",
        "--train-arg=--minibatch-sequences",
        "--train-arg=2",
        "--train-arg=--eval-every",
        "--train-arg=0",
        "--train-arg=--no-tensorboard",
        "--runs-dir",
        "{tmp}/runs",
        "--out",
        "{tmp}/out",
    ),
    bad("record", "-b", "-1", "scan", names="--max-bag-size", shows="-1", kind="out of range", core=True),
    bad("record", "--flush-interval", "0", "scan", names="--flush-interval", shows="0", kind="out of range"),
    bad("record", "-o", "{text}", "scan", names="--output", kind="a file, not a folder"),
    good("record", "-o", "{tmp}/bag", "scan", core=True, ready=r"record"),
    bad("replay", "/nonexistent/bag", names="bag", shows="/nonexistent/bag", kind="no bag", core=True),
    bad("replay", "{tmp}", "--rate", "0", names="--rate", shows="0", kind="out of range"),
    bad("replay", "{tmp}", "--clock", "-1", names="--clock", shows="-1", kind="out of range"),
    good("replay", "{bag}", "--rate", "2", core=True),
    bad("up", "fly", "--set", "sim.unknown=1", names="unknown", kind="undeclared parameter", core=True),
    bad("up", "fly", "--set", "delta.max_wait=-5.0", names="max_wait", shows="-5.0", kind="out of range"),
    bad("up", "fly", "--world", "moon", names="--world", shows="moon", kind="unknown choice"),
    bad("up", "fly", "--duration", "-1", names="--duration", shows="-1", kind="out of range"),
    bad("up", "hover", names="hover", kind="unknown profile"),
    good("up", "fly", "--dry-run", "--log-dir", "{tmp}/logs", core=True),
    bad("bench", "--out", "{tmp}", names="--out", kind="a folder", core=True),
    bad("bench", "--only", "everything", names="--only", shows="everything", kind="unknown choice"),
    good("bench", "--only", "inference", "--quick", "--out", "{tmp}/bench.json"),
    bad("demo", "--seed", "abc", names="--seed", shows="abc", kind="wrong type"),
    bad("demo", "--world", "moon", names="--world", shows="moon", kind="unknown choice"),
    good("demo", "--mode", "inprocess", "--world", "tunnel", "--runs-dir", "{tmp}/runs"),
]


# ------------------------------------------------------------------------------------------------- docs

DOC_BEGIN = "<!-- parameter tables: generated by `python tests/bad_input_table.py --write-docs` -->"
DOC_END = "<!-- end of the generated parameter tables -->"
DESIGN = Path(__file__).resolve().parent.parent / "docs" / "design.md"


def node_parameters(exe: str):
    return importlib.import_module(f"{NODE_EXECUTABLES[exe]}.parameters").NODES[exe]


def docs_section() -> str:
    from uav_common.parameters import markdown_table

    parts = [DOC_BEGIN, ""]
    for exe in NODE_EXECUTABLES:
        module = importlib.import_module(f"{NODE_EXECUTABLES[exe]}.parameters")
        tables = getattr(module, "NODE_TABLES", {}).get(exe)  # an executable of several nodes: a table each
        for title, params in tables or [("", node_parameters(exe))]:
            where = f"{NODE_EXECUTABLES[exe]}.parameters" + (f", {title}" if title else "")
            parts += [f"`{exe}` ({where}):", "", markdown_table(params), ""]
    parts += [
        "What each command-line tool refuses (exit code 2, one line naming the argument), as "
        "`tests/test_bad_input.py` runs it:",
        "",
        "| command | refused | kind |",
        "|---|---|---|",
    ]
    for c in CASES:
        if not c.valid and not c.node:
            shown = " ".join(a for a in c.args).replace("{tmp}", "DIR").replace("{text}", "README.md")
            parts.append(f"| `{c.exe}` | `{shown}` | {c.kind} |")
    parts += ["", DOC_END]
    return "\n".join(parts)


def replace_section(text: str, section: str) -> str:
    pattern = re.compile(re.escape(DOC_BEGIN) + r".*?" + re.escape(DOC_END), re.S)
    if not pattern.search(text):
        raise ValueError(f"{DESIGN}: no generated parameter section ({DOC_BEGIN})")
    return pattern.sub(lambda _: section, text)


if __name__ == "__main__":
    if sys.argv[1:] == ["--write-docs"]:
        DESIGN.write_text(replace_section(DESIGN.read_text(), docs_section()))
        print(f"wrote the parameter section of {DESIGN}")
    else:
        print(docs_section())
