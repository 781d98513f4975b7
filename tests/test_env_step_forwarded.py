"""A control step that starts at mj_step2 on forwarded data is the full step bit for bit, and the
env takes the full step when the state was changed from outside."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

import reflex_envs  # noqa: F401  (registers the environments)
from reflex_envs.sim.physics import step_joint_velocity


def _state(model: mujoco.MjModel, data: mujoco.MjData) -> bytes:
    """Everything mj_step reads of ``data`` (state, controls, warm start), as bytes."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state.tobytes()


def test_forwarded_step_equals_the_full_step_in_contact() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=0)
    u = env.unwrapped
    full, fast = mujoco.MjData(u.model), mujoco.MjData(u.model)
    mujoco.mj_copyData(full, u.model, u.data)
    mujoco.mj_copyData(fast, u.model, u.data)
    rng = np.random.default_rng(0)
    close = np.zeros(u.robot.nq)
    close[[8, 9, 12, 13]] = 1.0  # MCP and PIP of both fingers: the fingertips meet the object
    for k in range(80):
        qdot = (close + 0.3 * rng.uniform(-1, 1, u.robot.nq)) * u.robot.v_max * 0.5
        step_joint_velocity(u.model, full, u.robot, qdot, 5)
        step_joint_velocity(u.model, fast, u.robot, qdot, 5, forwarded=True)
        assert _state(u.model, full) == _state(u.model, fast), k
        assert full.contact.pos.tobytes() == fast.contact.pos.tobytes()
    assert full.ncon > 0


def test_env_takes_the_full_step_after_an_outside_change_of_the_state() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=1)
    u = env.unwrapped
    action = np.zeros(16, np.float32)
    action[15] = -1.0
    env.step(action)
    u.data.qpos[u.robot.qpos_adr[0]] += 0.05  # a user moves the arm between steps
    reference = mujoco.MjData(u.model)
    mujoco.mj_copyData(reference, u.model, u.data)
    step_joint_velocity(u.model, reference, u.robot, np.zeros(u.robot.nq), u.config.substeps)
    env.step(action)
    assert _state(u.model, reference) == _state(u.model, u.data)


def test_forwarded_step_of_no_substeps_takes_no_step() -> None:
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=2)
    u = env.unwrapped
    before = (u.data.time, _state(u.model, u.data))
    step_joint_velocity(u.model, u.data, u.robot, np.zeros(u.robot.nq), 0, forwarded=True)
    assert (u.data.time, _state(u.model, u.data)) == before


def test_env_steps_start_at_mj_step2_unless_the_state_was_changed(monkeypatch) -> None:
    """Ordinary steps take the forwarded path (one mj_step2 each); a step after an outside change
    of qpos does not."""
    calls = []
    step2 = mujoco.mj_step2
    monkeypatch.setattr(mujoco, "mj_step2", lambda m, d: (calls.append(1), step2(m, d)))
    env = gym.make("ReflexEnvs/Grasp-v0")
    env.reset(seed=3)
    after_reset = len(calls)  # the reset's settling steps take it too
    action = np.zeros(16, np.float32)
    action[15] = -1.0
    for _ in range(3):
        env.step(action)
    assert len(calls) == after_reset + 3
    u = env.unwrapped
    u.data.qpos[u.robot.qpos_adr[0]] += 0.01
    env.step(action)
    assert len(calls) == after_reset + 3
