

# Adapters (fixed text of every generated module): the reward inside
# legged_gym, mjlab and Isaac Lab. They read the framework's buffers into the
# signals this reward reads; a signal that has no buffer there is named in
# the error (pass it in `extra`). mjlab's and Isaac Lab's map the framework's
# joints onto the spec's robot (`JOINTS`) by name. In legged_gym the joint
# order must be the schema's (`pbrsc signals`).


def legged_gym_signals(env):
    """The signals of a legged_gym `LeggedRobot` (Isaac Gym), computed from
    its state tensors, so that they are also right just after `reset_idx`."""
    import torch
    from isaacgym.torch_utils import quat_rotate_inverse

    root = env.root_states
    quat = root[:, 3:7]
    n = env.num_envs
    time_out = env.time_out_buf.float()
    done = env.reset_buf.float()
    known = {
        "z": lambda: root[:, 2],
        "v": lambda: quat_rotate_inverse(quat, root[:, 7:10]),
        "omega": lambda: quat_rotate_inverse(quat, root[:, 10:13]),
        "g": lambda: quat_rotate_inverse(quat, env.gravity_vec),
        "v_world": lambda: root[:, 7:10],
        "omega_world": lambda: root[:, 10:13],
        "cmd": lambda: env.commands[:, :3],
        "q": lambda: env.dof_pos,
        "qd": lambda: env.dof_vel,
        "q_lo": lambda: env.dof_pos_limits[:, 0].expand(n, -1),
        "q_hi": lambda: env.dof_pos_limits[:, 1].expand(n, -1),
        "q_default": lambda: env.default_dof_pos.expand(n, -1),
        "qd_max": lambda: env.dof_vel_limits.expand(n, -1),
        "tau": lambda: env.torques,
        "tau_max": lambda: env.torque_limits.expand(n, -1),
        "a": lambda: env.actions,
        "force": lambda: env.contact_forces,
        "contact": lambda: (env.contact_forces[:, env.feet_indices, 2] > 1.0).float(),
        "dt": lambda: torch.full((n,), env.dt, device=env.device),
        "done": lambda: done,
        "timeout": lambda: time_out,
        "failed": lambda: done * (1.0 - time_out),
    }
    missing = [name for name in SIGNALS if name not in known]
    if missing:
        raise KeyError(
            "legged_gym has no buffer for the signals %s: add them to the dict" % ", ".join(missing))
    return {name: known[name]() for name in SIGNALS}


def legged_gym_compute_reward(env, reward, signals=None):
    """`LeggedRobot.compute_reward`: rew_buf and the per-term episode sums."""
    signals = legged_gym_signals(env) if signals is None else signals
    if getattr(env, "_pbrsc_started", False) is False:
        reward.reset(None, signals)
        env._pbrsc_started = True
    total, terms = reward.step(signals)
    env.rew_buf[:] = total
    for name, value in terms.items():
        if name in env.episode_sums:
            env.episode_sums[name] += value
    return total, terms


def legged_gym_reset(env, reward, env_ids, signals=None):
    """Call at the end of `reset_idx(env_ids)`: those envs start episodes."""
    if getattr(env, "_pbrsc_started", False) and len(env_ids) > 0:
        reward.reset(env_ids, legged_gym_signals(env) if signals is None else signals)


def _order(theirs, ours, what, where, rename):
    """Indices into `theirs` (a framework's joint or body names) that put
    them in the spec's order `ours`; `rename` maps a spec name to the
    framework's. A name the framework lacks is an error naming both lists."""
    theirs = list(theirs)
    wanted = [rename.get(name, name) for name in ours]
    missing = [name for name in wanted if name not in theirs]
    if missing:
        raise ValueError(
            "the spec's robot `%s` has %s %s that %s lacks; it has: %s (map names with rename={spec_name: its_name})"
            % (ROBOT, what, ", ".join(missing), where, ", ".join(theirs)))
    return [theirs.index(name) for name in wanted]


def _joint_ids(env, asset, entity, where, rename):
    """The framework's indices of the spec's joints, found once per env and asset."""
    import torch

    cache = env.__dict__.setdefault("_pbrsc_joint_order", {})
    if asset not in cache:
        cache[asset] = torch.as_tensor(
            _order(entity.joint_names, JOINTS, "joints", where, rename or {}), device=env.device)
    return cache[asset]


def _episode_signals(env):
    """`dt` and the episode flags, from the framework's termination manager."""
    import torch

    terms = env.termination_manager
    return {
        "dt": lambda: torch.full((env.num_envs,), env.step_dt, device=env.device),
        "done": lambda: (terms.terminated | terms.time_outs).float(),
        "timeout": lambda: terms.time_outs.float(),
        "failed": lambda: terms.terminated.float(),
    }


def mjlab_signals(env, asset="robot", command="twist", base_velocity="com", rename=None, extra=None):
    """The signals of an mjlab `ManagerBasedRlEnv`: the entity `asset`, the
    velocity command `command`; joints mapped onto the spec's by name.
    `base_velocity`: "com" (pbrsc's `v`, the centre of mass) or "link" (the
    base frame's origin, what mjlab's velocity terms read). `extra`: name ->
    function of env, for signals mjlab has no buffer for."""
    entity = env.scene[asset]
    data = entity.data
    j = _joint_ids(env, asset, entity, "mjlab's `%s`" % asset, rename)
    com = base_velocity == "com"
    known = {
        "z": lambda: data.root_link_pos_w[:, 2],
        "v": lambda: data.root_com_lin_vel_b if com else data.root_link_lin_vel_b,
        "omega": lambda: data.root_link_ang_vel_b,
        "g": lambda: data.projected_gravity_b,
        "v_world": lambda: data.root_com_lin_vel_w if com else data.root_link_lin_vel_w,
        "omega_world": lambda: data.root_link_ang_vel_w,
        "heading": lambda: data.heading_w,
        "cmd": lambda: env.command_manager.get_command(command)[:, :3],
        "q": lambda: data.joint_pos[:, j],
        "qd": lambda: data.joint_vel[:, j],
        "q_lo": lambda: data.joint_pos_limits[:, j, 0],
        "q_hi": lambda: data.joint_pos_limits[:, j, 1],
        "q_default": lambda: data.default_joint_pos[:, j],
        "tau": lambda: data.qfrc_actuator[:, j],
        "a": lambda: env.action_manager.action[:, j],
        **_episode_signals(env),
        **(extra or {}),
    }
    return _gather(known, "mjlab")


def isaaclab_signals(env, asset="robot", command="base_velocity", rename=None, extra=None):
    """The signals of an Isaac Lab manager-based env: the articulation
    `asset`, the velocity command `command`; joints mapped by name."""
    art = env.scene[asset]
    data = art.data
    j = _joint_ids(env, asset, art, "Isaac Lab's `%s`" % asset, rename)
    known = {
        "z": lambda: data.root_pos_w[:, 2],
        "v": lambda: data.root_lin_vel_b,
        "omega": lambda: data.root_ang_vel_b,
        "g": lambda: data.projected_gravity_b,
        "v_world": lambda: data.root_lin_vel_w,
        "omega_world": lambda: data.root_ang_vel_w,
        "heading": lambda: data.heading_w,
        "cmd": lambda: env.command_manager.get_command(command)[:, :3],
        "q": lambda: data.joint_pos[:, j],
        "qd": lambda: data.joint_vel[:, j],
        "q_lo": lambda: data.joint_pos_limits[:, j, 0],
        "q_hi": lambda: data.joint_pos_limits[:, j, 1],
        "q_default": lambda: data.default_joint_pos[:, j],
        "qd_max": lambda: data.joint_vel_limits[:, j],
        "tau": lambda: data.applied_torque[:, j],
        "tau_max": lambda: data.joint_effort_limits[:, j],
        "a": lambda: env.action_manager.action[:, j],
        **_episode_signals(env),
        **(extra or {}),
    }
    return _gather(known, "Isaac Lab")


def _gather(known, framework):
    missing = [name for name in SIGNALS if name not in known]
    if missing:
        raise KeyError(
            "%s has no buffer for the signals %s: pass extra={name: function of env}"
            % (framework, ", ".join(missing)))
    return {name: known[name]() for name in SIGNALS}


class _Shared:
    """One env's pbrsc reward, shared by the per-term terms of its reward
    manager: computed once per step, reset once the framework's reset is
    complete (by the post-reset hook), so that a potential's first value
    is that of the state the episode starts from."""

    def __init__(self, env, signals_fn, steps_per_iteration):
        import torch

        self.env, self.signals_fn = env, signals_fn
        self.steps_per_iteration = int(steps_per_iteration)
        self.reward = Reward(env.num_envs)
        self.started = False
        self.step_of = -1
        self.terms = {}
        self.pending = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)

    def term(self, name):
        env = self.env
        if not self.started:
            raise RuntimeError(
                "the pbrsc reward was stepped before any reset: call env.reset() first "
                "(rsl_rl's wrappers do), and install the post-reset hook (mjlab_wire / isaaclab_wire)")
        if self.step_of != env.common_step_counter:
            # The framework counts steps per env; a curriculum counts all
            # envs' steps, or the runner's iterations of `steps_per_iteration`.
            done = env.common_step_counter
            self.reward.set_progress(done // self.steps_per_iteration, done * env.num_envs)
            total, terms = self.reward.step(self.signals_fn(env))
            # What the clip at 0 (`only_positive`) took off, as a term of its own.
            terms["pbrsc_clip"] = total - sum(terms.values())
            self.terms, self.step_of = terms, env.common_step_counter
        return self.terms[name] / env.step_dt

    def mark(self, env_ids):
        if env_ids is None or isinstance(env_ids, slice):
            self.pending[:] = True
        else:
            self.pending[env_ids] = True

    def post_reset(self, env_ids=None):
        """The reset is complete (commands resampled, state written): start those episodes."""
        if env_ids is None or isinstance(env_ids, slice):
            ids = self.pending.nonzero().flatten()
        else:
            ids = env_ids
        if len(ids) == 0:
            return
        signals = self.signals_fn(self.env)
        if not self.started:
            self.reward.reset(None, signals)
            self.started = True
        else:
            self.reward.reset(ids, signals)
        self.pending[ids] = False


def _shared(env, signals_fn, steps_per_iteration):
    registry = env.__dict__.setdefault("_pbrsc", {})
    if FINGERPRINT not in registry:
        registry[FINGERPRINT] = _Shared(env, signals_fn, steps_per_iteration)
    return registry[FINGERPRINT]


def _term_names():
    return list(TERMS) + (["pbrsc_clip"] if _ONLY_POSITIVE else [])


def mjlab_wire(cfg, signals_fn=None, steps_per_iteration=24, **params):
    """Adds this reward to an mjlab `ManagerBasedRlEnvCfg`: one reward term
    per pbrsc term (weight 1; mjlab multiplies by weight and step_dt, so each
    returns its value / step_dt and `Episode_Reward/<term>` logs it), and a
    recorder term whose `record_post_reset` starts the episodes once mjlab's
    reset is complete. A `curriculum` counts iterations of
    `steps_per_iteration` env steps (rsl_rl's `num_steps_per_env`).
    `params` go to `mjlab_signals` (asset, command, base_velocity, rename,
    extra)."""
    from mjlab.managers import RecorderTerm, RecorderTermCfg
    from mjlab.managers.reward_manager import RewardTermCfg

    fn = signals_fn or (lambda env: mjlab_signals(env, **params))

    class PbrscTerm:
        def __init__(self, cfg, env):
            self.shared = _shared(env, fn, steps_per_iteration)

        def reset(self, env_ids=None):
            self.shared.mark(env_ids)

        def __call__(self, env, term):
            return self.shared.term(term)

    class PbrscPostReset(RecorderTerm):
        def __init__(self, cfg, env):
            super().__init__(cfg, env)
            self.shared = _shared(env, fn, steps_per_iteration)

        def record_post_reset(self, env_ids):
            self.shared.post_reset(env_ids)

    for name in _term_names():
        if name in cfg.rewards:
            raise ValueError("the task already has a reward term `%s`: rename the spec's term" % name)
        cfg.rewards[name] = RewardTermCfg(func=PbrscTerm, weight=1.0, params={"term": name})
    cfg.recorders = dict(getattr(cfg, "recorders", None) or {})
    cfg.recorders["pbrsc_post_reset"] = RecorderTermCfg(func=PbrscPostReset)
    return cfg


def isaaclab_wire(cfg, signals_fn=None, steps_per_iteration=24, **params):
    """Adds this reward to an Isaac Lab `ManagerBasedRLEnvCfg`: one reward
    term per pbrsc term (as `mjlab_wire`), and an observation group
    `pbrsc_post_reset` whose one term starts the pending episodes: Isaac Lab
    computes observations after the reset is complete and the commands are
    updated, the state the agent starts from. `params` go to
    `isaaclab_signals`."""
    from isaaclab.managers import ManagerTermBase, ObservationGroupCfg, ObservationTermCfg, RewardTermCfg

    fn = signals_fn or (lambda env: isaaclab_signals(env, **params))

    class PbrscTerm(ManagerTermBase):
        def __init__(self, cfg, env):
            super().__init__(cfg, env)
            self.shared = _shared(env, fn, steps_per_iteration)

        def reset(self, env_ids=None):
            self.shared.mark(env_ids)

        def __call__(self, env, term):
            return self.shared.term(term)

    class PbrscPostReset(ManagerTermBase):
        def __init__(self, cfg, env):
            super().__init__(cfg, env)
            self.shared = _shared(env, fn, steps_per_iteration)

        def __call__(self, env):
            import torch

            self.shared.post_reset()
            return torch.zeros(env.num_envs, 1, device=env.device)

    for name in _term_names():
        if getattr(cfg.rewards, name, None) is not None:
            raise ValueError("the task already has a reward term `%s`: rename the spec's term" % name)
        setattr(cfg.rewards, name, RewardTermCfg(func=PbrscTerm, weight=1.0, params={"term": name}))
    group = ObservationGroupCfg()
    group.hook = ObservationTermCfg(func=PbrscPostReset)
    group.concatenate_terms = True
    group.enable_corruption = False
    setattr(cfg.observations, "pbrsc_post_reset", group)
    return cfg
