"""The whole input surface, once: every key's physically meaningless values are refused in one
line naming the key, before anything runs or is written, or accepted for a stated reason.

Each case composes the config as the CLI does (Hydra, ``conf/``) and asks the CLI's own check of a
job (:func:`cbh_exu.app.cli.check_job`: task, folder, parameters, run size, the runner's input
check), the one that runs before Hydra makes a run folder. The accepted cases name their reason
(the same list is in :mod:`cbh_exu.checks`' docstring); those accepted because their run fails
or falls honestly are run (short) to show that it does.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import open_dict, read_write

from cbh_exu.app import cli
from cbh_exu.app.config import CONF_DIR, register_configs, to_params

#: overrides -> the words of the one-line refusal (the key first)
REFUSED = {
    # design (cbh_exu/params/groups.py Design)
    "design.depth=0": ["design.depth", "> 0"],
    "design.depth=1e3": ["contact.k_z", "cannot carry"],  # a 22.5 kg beam sinks 0.39 m
    "design.height=1e-6": ["contact.k_z", "cannot carry"],  # no height to sink into
    "design.thickness=-1e-3": ["design.thickness", "> 0"],
    "design.thickness=1": ["contact.k_z", "cannot carry"],
    "design.width=100": ["contact.k_z", "cannot carry"],
    "design.omega=nan": ["design.omega", "finite"],
    "design.omega=inf": ["design.omega", "finite"],
    "design.omega=2000": ["design.omega", "steps a turn", "sim.dt <="],
    "design.offset_angle=3.14": ["design.offset_angle", "inside the ground"],
    "design.material=wood": ["design.material", "aluminium"],
    "design.youngs_modulus=-1": ["design.youngs_modulus", "> 0"],
    "design.density=1e9": ["contact.k_z", "cannot carry"],
    "design.yield_strength=0": ["design.yield_strength", "> 0"],
    "design.shape=circle design.radius=1e-6": ["contact.k_z", "cannot carry"],
    "design.shape=ellipse_trim design.total_length=1e3": ["inside the ground"],
    "design.shape=triangle design.total_length=0.1": ["design.total_length", "chord"],
    "design.shape=polyline design.points=[[0,0]] beam.n_elements=8": ["design.points"],
    "design.head_n_chords=1": ["design.head_n_chords"],
    "design.head_n_chords=1000000000": ["design.head_n_chords", "1024", "CBH_ALLOW_LARGE"],
    # foot, head
    "foot.length_L=0": ["foot.length_L", "> 0"],
    "foot.mass_M=1e9": ["contact.k_z", "cannot carry"],
    "foot.mass_M=1e-9": ["contact.k_z", "foot.mass_M", "bounce", "sim.dt <="],
    "foot.pitch_inertia_model=cube": ["foot.pitch_inertia_model"],
    "head.mass_top_M=1e9": ["contact.k_z", "cannot carry"],
    "head.rotor_mass_m=-1": ["head.rotor_mass_m"],
    "head.rotor_radius_r=100": ["head.rotor_radius_r", "ground"],
    "head.gain_k_ctrl=-1": ["head.gain_k_ctrl"],
    "head.direction=0": ["head.direction"],
    # (the report's start: the converged model's static start takes no initial speed at all)
    "model=report head.initial_speed=1e6": ["head.initial_speed", "steps a turn"],
    "head.initial_speed=1e6": ["head.initial_speed", "start.kind=static"],
    "head.initial_speed=nan": ["head.initial_speed", "finite"],
    # contact
    "contact.mu_slide=-1": ["contact.mu_slide"],
    "contact.mu_stick=0.1": ["contact.mu_stick", "contact.mu_slide"],
    "contact.k_z=0": ["contact.k_z", "cannot carry"],
    "contact.k_z=1e12": ["contact.k_z", "bounce", "contact.k_z <="],
    "contact.d_z=-1": ["contact.d_z"],
    "contact.stickyness=1": ["contact.stickyness", "in the air"],
    "contact.points=3": ["contact.points"],
    "contact.backend=matlab": ["contact.backend"],
    # beam
    "beam.kind=spaghetti": ["beam.kind", "rigid_chain"],
    "beam.n_elements=15": ["beam.n_elements", "even"],
    "beam.n_elements=20000": ["beam.n_elements", "1024", "CBH_ALLOW_LARGE"],
    "beam.joint_damping_d=-1": ["beam.joint_damping_d"],
    "beam.formulation=soup": ["beam.formulation"],
    # sim
    "sim.t_end=-1": ["sim.t_end", "> 0"],
    "sim.t_end=1e9": ["sim.t_end / sim.dt", "time steps"],
    "sim.dt=1e-12 sim.t_end=2 sim.record_every=1000000000": ["sim.t_end / sim.dt", "2e+12"],
    "sim.dt=1": ["design.omega", "steps a turn"],
    "sim.dt=20": ["sim.dt", "sim.t_end"],
    "sim.spectral_radius=1.5": ["sim.spectral_radius"],
    "sim.spectral_radius=1": ["sim.spectral_radius", "< 1", "tree"],
    "sim.newton_rel_tol=1e3": ["sim.newton_rel_tol", "< 1"],
    "sim.newton_abs_tol=1e9": ["sim.newton_abs_tol", "weight"],
    "sim.newton_max_iter=0": ["sim.newton_max_iter"],
    "sim.newton_max_iter=1000000000": ["sim.newton_max_iter", "1000", "CBH_ALLOW_LARGE"],
    "sim.gravity_g=0": ["sim.gravity_g", "> 0"],
    "sim.gravity_g=1e9": ["contact.k_z", "cannot carry"],
    "sim.speed_window=20 sim.t_end=3": ["sim.speed_window", "sim.t_end"],
    "sim.speed_window=1e-9": ["sim.speed_window", "sample"],
    "sim.record_every=1000000000": ["sim.speed_window", "sample"],
    "sim.t_end=300": ["MB", "sim.record_every="],
    "sim.contact_update=sometimes": ["sim.contact_update"],
    # top-level keys
    "task=size eps=nan": ["eps", "finite"],
    "task=size eps=[1,inf,2]": ["eps", "finite"],
    "task=size eps=-1": ["eps", "> 0"],
    "task=frequency eps=0": ["no point of task=frequency", "design.omega"],
    "task=size n=0": ["n must be an integer >= 1"],
    "task=size n=1000000000": ["points of task=size", "10000", "CBH_ALLOW_LARGE"],
    "workers=0": ["workers", ">= 1"],
    "workers=-1": ["workers", ">= 1"],
    "robust=0": ["robust", ">= 1"],
    "task=size robust=100000": ["robust = 100000", "10000"],
    "continuation=sideways task=frequency": ["continuation", "up, down, both"],
    "continuation=up task=size": ["continuation", "design.omega alone"],
    "continuation=up": ["continuation", "task=frequency"],
    "continuation=up task=frequency robust=2": ["continuation takes no robust"],
    "animate=maybe": ["animate"],
    # task keys (conf/task/*.yaml)
    "task=size task.eps_range=[1.2,0.8]": ["eps_range", "increasing"],
    "task=size task.eps_range=[0,1]": ["eps_range", "> 0"],
    "task=size task.n_points=1": ["n must be >= 2"],
    "task=size task.n_points=20000": ["points of task=size", "10000"],
    "task=size task.mode=sideways": ["mode"],
    "task=size task.couplings={design.depth:nan}": ["couplings.design.depth", "finite"],
    "task=frequency task.follow=maybe": ["follow"],
    "task=search task.n_trials=0": ["task.n_trials"],
    "task=search task.n_trials=1000000": ["task.n_trials", "10000"],
    "task=search task.window=0": ["task.window"],
    "task=search task.seed=-1": ["task.seed"],
    "task=search task.worker=-1": ["task.worker"],
    "task=search task.sampler=nope": ["task.sampler"],
    "task=search task.constraint_mode=maybe": ["task.constraint_mode"],
    "task=search task.max_stress_ratio=-1": ["task.max_stress_ratio"],
    "task=search task.min_hop_height=-1": ["task.min_hop_height"],
    "task=search task.max_slide_share=2": ["task.max_slide_share"],
    "task=search task.start=maybe": ["task.start"],
    "task=search task.params={design.depth:{low:1,high:0.1}}": ["task.params.design.depth"],
    "task=search eps=1": ["task=search takes no eps"],
    "task=robustness task.n_phases=0": ["task.n_phases"],
    "task=robustness task.n_phases=100000": ["task.n_phases", "10000"],
    "task=robustness task.omega_deltas=[-100]": ["omega + delta", "> 0"],
    "task=robustness task.omega_deltas=[0,1e9]": ["task.omega_deltas", "steps a turn"],
    "task=robustness task.omega_deltas=[nan]": ["task.omega_deltas", "finite"],
    "task=robustness n=3": ["task=robustness takes no n"],
    "task=fidelity task.rigid_n=[7]": ["task.rigid_n", "even"],
    "task=fidelity task.rigid_n=[100000]": ["task.rigid_n", "1024"],
    "task=fidelity task.t_end=-1": ["task.t_end"],
    "task=fidelity task.t_end=1e9": ["task.t_end", "time steps"],
    "task=fidelity task.simulate=maybe": ["task.simulate"],
    "task=fmu task.fmi=4": ["task.fmi"],
    "task=fmu task.validate=3": ["task.validate"],
    "task=fmu task.can_get_and_set_state=maybe": ["task.can_get_and_set_state"],
    "task=sensitivity task.conf_level=1.5": ["task.conf_level"],
    "task=sensitivity task.num_resamples=5": ["task.num_resamples"],
    "task=sobol task.n_base=1": ["task.n_base"],
    "task=sobol task.n_base=100000": ["task.n_base", "10000"],
    "task=sensitivity task.method=guess": ["task.method"],
    "task=sensitivity task.params={design.depth:{rel:-1}}": ["task.params.design.depth"],
    "task=sensitivity sim.t_end=1e9": ["sim.t_end / sim.dt"],
    "task=gait_map task.omega_range=[30,14]": ["task.omega_range"],
    "task=gait_map task.n_omega=1": ["task.n_omega"],
    "task=gait_map task.n_omega=1000 task.n_eps=1000": ["task.n_omega", "10000"],
    "task=compare_methods task.budgets=[0]": ["task.budgets"],
    "task=compare_methods task.seeds=[]": ["task.seeds"],
    "task=compare_methods task.samplers=[nope]": ["task.samplers"],
    "task=compare_methods task.budgets=[100000]": ["task.budgets", "10000"],
    "task=optimize task.rounds=0": ["rounds"],
    "task=optimize task.accept=maybe": ["accept"],
    "task=optimize task.stages=[fmu]": ["fmu"],
    "task=optimize n=1": ["n must be an integer >= 2"],
    "task=optimize eps=1": ["task=optimize takes no eps"],
    "task=optimize task.rounds=1000": ["task.rounds = 1000", "10000"],
}

#: overrides -> why the value is accepted (physical, or honest: its run fails or falls)
ACCEPTED = {
    "design.depth=1e-6": "a straight vertical beam: a degenerate ellipse, still a robot",
    "design.height=100": "a 100 m beam: the model computes any size its ground carries",
    "design.thickness=1e-9": "FALLS: the beam cannot carry the head",
    "design.width=1e-9": "FALLS: the beam cannot carry the head",
    "design.omega=1e-9": "no drive: the robot stands (a passive robot is a robot)",
    "design.offset_angle=6.33": "angles are periodic: 6.33 rad is 0.0468 rad",
    "design.youngs_modulus=1": "FALLS: a beam of rubber under the head",
    "design.youngs_modulus=1e20": "FAILS: Newton does not converge at the step (reported)",
    "design.density=1e-9": "a beam of negligible mass: the head and foot carry the dynamics",
    "design.yield_strength=1": "every run yields: not a success (the stress check's answer)",
    "design.head_n_chords=2": "a head as long as half the curve: a design",
    "foot.length_L=1e-9": "FALLS: a foot without length topples",
    # the same robots released from the stress-free shape (the report's start) fall
    "model=report design.youngs_modulus=1": "FALLS: released, a rubber beam folds under the head",
    "model=report foot.length_L=1e-9": "FALLS: released, a foot without length topples",
    "foot.length_L=1e3": "a 1 km plate: its inertia is computed as any other",
    "head.mass_top_M=1e-9": "a head without mass: the rotor drives the beam's end",
    "head.rotor_mass_m=0": "no eccentric mass: nothing drives the beam",
    "head.gain_k_ctrl=0": "no controller: the rotor keeps its initial speed",
    "head.gain_k_ctrl=1e9": "FAILS: a controller stiffer than the step (reported)",
    "head.initial_angle=1e9": "angles are periodic",
    "contact.mu_slide=1e9 contact.mu_stick=1e9": "a ground that never slides (the no-slip"
                                                 " limit of the law)",
    "contact.d_z=1e12": "FAILS: a dashpot ground beyond the step (reported)",
    "contact.k_xy=1e12": "FAILS: a tangential spring beyond the step (reported)",
    "contact.stickyness=0": "no stance hysteresis: the report's law without its band",
    # in the physical start (model=converged) the overdamped beam simply runs (a stiff robot)
    "model=report beam.joint_damping_d=1e9": "FAILS: an overdamped beam beyond the step in the"
                                             " report's start (reported)",
    "beam.n_elements=2": "the head and one elastic element: the coarsest chain",
    "sim.t_end=1e-6 sim.dt=1e-7": "10 steps: a short run (the speed window is its last 80 %)",
    "sim.spectral_radius=0": "generalized-alpha's strongest numerical damping, within its range",
    "sim.gravity_g=1e-9": "a robot that floats: gravity > 0 lands it, eventually",
    "sim.dt=4e-3": "18 steps per bounce of the foot: the coarsest step of bench_speed.py",
    "task=frequency eps=[0,19,20]": "a point that cannot be made is a failed point of the sweep"
                                    " (its row says why); refused when no point can be made",
    "task=gait_map task.omega_range=[14,3000]": "the map's points that cannot run are failed"
                                                " points of the map",
    "robust=4": "task=simulate warns that it ignores robust (task=robustness runs K starts)",
    "animate=3": "OmegaConf reads a non-zero integer as true",
    "workers=1000": "capped at the cores with one note on the console",
}


@pytest.fixture(scope="module")
def composer():
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield
    GlobalHydra.instance().clear()


def job(overrides: str):
    """The composed job config (without ``hydra``) of ``overrides``, Hydra's config set."""
    cfg = compose("config", overrides=overrides.split(), return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    out = cfg.copy()
    with read_write(out), open_dict(out):
        del out["hydra"]
    return out


def refusal(overrides: str, folder: Path) -> str:
    """'' when the CLI's check of the job passes, else its one line."""
    try:
        cli.check_job(job(overrides), folder)
    except Exception as exc:  # noqa: BLE001 -- what the CLI would print
        if not cli._is_user_error(exc):
            raise
        return cli.one_line(exc)
    return ""


@pytest.mark.parametrize("overrides", list(REFUSED))
def test_a_meaningless_value_is_refused_in_one_line_naming_the_key(composer, tmp_path,
                                                                   overrides):
    line = refusal(overrides, tmp_path / "run")
    assert line, f"{overrides} was accepted"
    assert "\n" not in line
    for word in REFUSED[overrides]:
        assert word in line, (word, line)
    assert not (tmp_path / "run").exists()  # the check writes nothing


@pytest.mark.parametrize("overrides", list(ACCEPTED))
def test_an_extreme_value_with_a_reason_is_accepted(composer, tmp_path, overrides):
    assert refusal(overrides, tmp_path / "run") == "", ACCEPTED[overrides]


HONEST = [o for o, why in ACCEPTED.items() if why.startswith(("FAILS", "FALLS"))]


@pytest.mark.slow
@pytest.mark.parametrize("overrides", HONEST)
def test_an_accepted_value_whose_run_fails_or_falls_says_so(composer, overrides):
    from cbh_exu.evaluate import evaluate

    p = to_params(job(overrides)).replace(sim={"t_end": 1.0})
    m = evaluate(p).metrics
    assert not m["success"]
    if ACCEPTED[overrides].startswith("FAILS"):
        assert not m["ok"] and m["reason"] and math.isnan(m["speed"])
    elif p.start.kind == "static":  # a robot that cannot stand has no static equilibrium
        assert not m["ok"] and "found no equilibrium" in m["reason"] and math.isnan(m["speed"])
    else:  # released from the stress-free shape (model=report), it falls
        assert m["fallen"]
