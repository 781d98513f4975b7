"""The joint table of the protocol spec (docs/hardware.md), generated from the robot MJCF.

Names and order are :data:`~reflex_envs.sim.robot.JOINTS`; position limits, velocity limits and
efforts are read from the MJCF (joint ranges, ``velocity_limit/<joint>`` numerics, actuator
force ranges); home is the Grasp env's home configuration (what ``home`` parks the sim at).
"""

from __future__ import annotations

from reflex_envs.envs.grasp import home_configuration
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.sim.robot import JOINTS, RobotInfo, load_robot_spec

BEGIN = "<!-- joint-table:begin (python scripts/hardware_joint_table.py --write) -->"
END = "<!-- joint-table:end -->"


def joint_table_markdown() -> str:
    """The table as markdown, one row per joint in wire order (index 0-14)."""
    robot = RobotInfo.from_model(load_robot_spec().compile())
    home = home_configuration(GraspTaskConfig())
    rows = [
        "| index | joint | q_min [rad] | q_max [rad] | v_max [rad/s] | effort [N m] | home [rad] |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, name in enumerate(JOINTS):
        rows.append(
            f"| {i} | `{name}` | {robot.q_min[i]:.4f} | {robot.q_max[i]:.4f} | "
            f"{robot.v_max[i]:.4f} | {robot.effort_max[i]:.4g} | {home[i]:.4f} |"
        )
    return "\n".join(rows)


def replace_block(text: str, table: str) -> str:
    """``text`` with the block between :data:`BEGIN` and :data:`END` replaced by ``table``."""
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    return f"{text[:start]}\n{table}\n{text[end:]}"


def documented_block(text: str) -> str:
    """The table currently between the markers of ``text``."""
    return text[text.index(BEGIN) + len(BEGIN) : text.index(END)].strip()


