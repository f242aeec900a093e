import json
import platform
import subprocess
import sys

import numpy as np
import pytest
import torch

from atr_tamp.train import TrainConfig, train
from atr_tamp.train_cli import train_main

pytestmark = pytest.mark.usefixtures("torch_single_thread")
TINY = ["--points-per-object", "16", "--eval-episodes", "1", "--eval-sampled-episodes", "1"]


def _tiny(**changes):
    config = TrainConfig(skill="place-onto", iterations=6, eval_every=3, eval_episodes=1,
                         eval_sampled_episodes=1,
                         points_per_object=16, sampler_batch=8, log_every=0, seed=3)
    for key, value in changes.items():
        setattr(config, key, value)
    return config


def test_cli_smoke_writes_curve_config_and_checkpoint(tmp_path, capsys):
    out = tmp_path / "run"
    code = train_main(["--skill", "place-onto", "--sampler", "atr", "--iterations", "4",
                       "--seed", "0", "--out", str(out), "--eval-every", "2", "--json",
                       "--quiet", *TINY])
    assert code == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["iterations"] == 4
    for name in ("learning_curve.csv", "learning_curve.png", "config.yaml", "checkpoint.pt",
                 "policy.pt", "summary.json"):
        assert (out / name).is_file(), name
    rows = (out / "learning_curve.csv").read_text().splitlines()
    # The untrained policy's evaluation, then one every 2 iterations.
    assert rows[0].startswith("iteration,problem_success") and len(rows) == 4
    assert [row.split(",")[0] for row in rows[1:]] == ["0", "2", "4"]
    assert TrainConfig.from_yaml(out / "config.yaml").iterations == 4
    from atr_tamp.policy import load_policy

    assert load_policy(out / "policy.pt", "place-onto").points_per_object == 16


def test_progress_bar_shows_the_live_success_rate_and_the_evaluations(tmp_path, capsys):
    train(_tiny(log_every=2), tmp_path / "run")
    err = capsys.readouterr().err
    # tqdm's bar: label, count, rate, and the run's own status beside it.
    assert "place-onto/atr" in err and "6/6" in err and "it/s" in err
    assert "success=" in err and "(last 6)" in err and "infeasible=" in err
    assert "[place-onto/atr] eval at 6: problems" in err


def test_progress_lines_go_to_a_callback_instead_of_a_bar(tmp_path, capsys):
    lines: list[str] = []
    train(_tiny(log_every=3), tmp_path / "run", progress=lines.append)
    status = [line for line in lines if " it/s" in line]
    assert [line.split()[1] for line in status] == ["3/6", "6/6"]
    assert all("success " in line and "successes " in line for line in status)
    assert sum("eval at" in line for line in lines) == 3
    assert capsys.readouterr().err.count("it/s") == 0


def test_learning_curve_png_plots_every_evaluation_set(tmp_path):
    from PIL import Image

    from atr_tamp.train import write_curve_png

    rows = [{"iteration": 0, "problem_success": 0.2, "sampled_success": 0.9,
             "train_success": None},
            {"iteration": 50, "problem_success": 0.6, "sampled_success": 0.4,
             "train_success": 0.1},
            {"iteration": 100, "problem_success": 0.7, "sampled_success": 0.5,
             "train_success": 0.3}]
    path = write_curve_png(tmp_path / "curve.png", rows, "place-onto, atr")
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert image.shape == (400, 640, 3)
    # matplotlib's first three colours: problems, sampled tasks, training.
    for colour in ((31, 119, 180), (255, 127, 14), (44, 160, 44)):
        assert (np.abs(image - colour).sum(axis=2) < 30).sum() > 100, colour
    assert not list(tmp_path.glob("*.tmp*"))


def test_cli_bad_input_exits_2(tmp_path, capsys):
    assert train_main(["--skill", "fly", "--out", str(tmp_path)]) == 2
    assert "unknown skill 'fly'" in capsys.readouterr().err
    assert train_main(["--skill", "place-onto", "--sampler", "nope", "--out",
                       str(tmp_path)]) == 2
    bad = tmp_path / "bad.yaml"
    bad.write_text("learning_rat: 1\n")
    assert train_main(["--config", str(bad), "--out", str(tmp_path)]) == 2
    assert "learning_rat" in capsys.readouterr().err
    assert train_main(["--resume", "--out", str(tmp_path / "empty")]) == 2
    with pytest.raises(SystemExit) as error:
        train_main(["--iterations", "x", "--out", str(tmp_path)])
    assert error.value.code == 2


def test_config_yaml_round_trip(tmp_path):
    config = _tiny(sampler="uniform")
    config.policy.head_widths = (32, 16)
    path = config.write_yaml(tmp_path / "c.yaml")
    assert TrainConfig.from_yaml(path) == config


# The scripted heuristic acts throughout, on typed targets, so that the tiny runs have
# successes and the policy learns from the first one.
LEARNING = {"learning_starts": 1, "scripted_warmup_iterations": 6, "scripted_fraction": 1.0,
            "typed_targets": True}


# Seeds whose six tiny iterations include a success (most prior tasks are infeasible).
SEEDS_WITH_A_SUCCESS = {"atr": 9, "uniform": 1}


def _straight_and_resumed(tmp_path, run):
    """Train six tiny iterations straight and as 3 + 3 resumed; the two policies must agree.

    Returns both results and both final checkpoints.
    """
    straight = train(_tiny(**run), tmp_path / "straight")
    train(_tiny(iterations=3, **run), tmp_path / "split")
    resumed = train(_tiny(**run), tmp_path / "split", resume=True)
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=True)
    for key, value in a["policy"].items():
        torch.testing.assert_close(value, b["policy"][key], rtol=0, atol=0)
    return straight, resumed, a, b


@pytest.mark.parametrize("sampler", ["atr", "uniform"])
def test_resume_gives_the_same_policy(tmp_path, sampler):
    run = {"sampler": sampler, "seed": SEEDS_WITH_A_SUCCESS[sampler], **LEARNING}
    straight, resumed, a, b = _straight_and_resumed(tmp_path, run)
    assert straight.train_successes > 0
    assert (a["replay"]["reward"] == b["replay"]["reward"]).all()
    assert straight.curve == [
        {**row, "seconds": straight.curve[k]["seconds"]} for k, row in enumerate(resumed.curve)]
    # Seconds count the whole run, across the resumption.
    seconds = [row["seconds"] for row in resumed.curve]
    assert seconds == sorted(seconds) and seconds[0] >= 0


def test_policy_learns_only_once_the_buffer_holds_learning_starts_successes(tmp_path):
    run = {**LEARNING, "seed": SEEDS_WITH_A_SUCCESS["atr"]}
    waiting = train(_tiny(**{**run, "learning_starts": 1000}), tmp_path / "waiting")
    learning = train(_tiny(**run), tmp_path / "learning")
    assert waiting.train_successes == learning.train_successes > 0
    untouched = torch.load(tmp_path / "waiting" / "checkpoint.pt", weights_only=True)
    learned = torch.load(tmp_path / "learning" / "checkpoint.pt", weights_only=True)
    assert untouched["optimizer"]["state"] == {}
    assert any(not torch.equal(value, untouched["policy"][key])
               for key, value in learned["policy"].items())


@pytest.mark.parametrize("sampler, options", [("vds", {"ensemble_size": 2}),
                                              ("plr", {"min_replayable": 2})])
def test_the_baseline_samplers_train_and_resume_exactly(tmp_path, sampler, options):
    run = {"sampler": sampler, "sampler_options": options, **LEARNING}
    straight, resumed, a, b = _straight_and_resumed(tmp_path, run)
    assert np.array_equal(a["sampler"]["vectors"], b["sampler"]["vectors"])
    assert [row["problem_success"] for row in straight.curve] == \
        [row["problem_success"] for row in resumed.curve]
    if sampler == "plr":  # PLR replayed a buffered task: fewer entries than tasks run
        assert len(a["sampler"]["buffer"]["scores"]) < 6 == a["sampler"]["buffer"]["episodes"]
    # The saved config lists every hyperparameter of the sampler, defaults included.
    saved = TrainConfig.from_yaml(tmp_path / "split" / "config.yaml")
    assert saved.sampler_options.items() >= options.items()
    assert "learning_rate" in saved.sampler_options and "encoder" in saved.sampler_options


def test_sampler_options_are_checked_against_the_sampler(tmp_path):
    config = _tiny(sampler_options={"beta": 0.0, "k_nearest": 3})
    built = config.sampler_config()
    assert (built.beta, built.k_nearest, built.batch_size) == (0.0, 3, 8)
    assert config.resolved().sampler_options["neighbour_subset"] == 256
    assert config.resolved().resolved() == config.resolved()
    for options, message in (({"replay_probability": 0.5}, "unknown field.*known: .*beta"),
                             ({"batch_size": 4}, "sampler_batch"),
                             ({"prior": {}}, "typed_targets"),
                             ([1, 2], "mapping")):
        with pytest.raises(ValueError, match=message):
            _tiny(sampler_options=options).validate()
    with pytest.raises(ValueError, match="replay_probability"):
        _tiny(sampler="plr", sampler_options={"replay_probability": 2.0}).validate()
    assert _tiny().with_settings(["sampler_options.epsilon=0.2"]).sampler_config().epsilon == 0.2
    nested = _tiny().with_settings(["sampler_options.encoder.relation_dim=32"])
    assert nested.sampler_config().encoder.relation_dim == 32
    with pytest.raises(ValueError, match="relation_dimm"):
        _tiny().with_settings(["sampler_options.encoder.relation_dimm=32"]).validate()


def test_resume_refuses_another_config(tmp_path):
    train(_tiny(iterations=1, eval_every=1), tmp_path)
    with pytest.raises(ValueError, match="learning_rate"):
        train(_tiny(learning_rate=1e-3), tmp_path, resume=True)


def test_a_saved_config_without_a_later_option_reads_back_as_it_ran(tmp_path, monkeypatch):
    import atr_tamp.train as training

    # Pretend "diversity" was added later, and runs saved before it ran with the log.
    monkeypatch.setattr(training, "SAMPLER_OPTIONS_BEFORE", {"diversity": "log_distance"})
    saved = _tiny().resolved().to_dict()
    del saved["sampler_options"]["diversity"]
    assert TrainConfig.from_saved(saved).sampler_config().diversity == "log_distance"
    assert TrainConfig.from_dict(saved).sampler_config().diversity == "distance"  # a user's
    uniform = {**_tiny(sampler="uniform").resolved().to_dict()}
    assert TrainConfig.from_saved(uniform).sampler_options == uniform["sampler_options"]
    # Resuming such a run: its checkpoint's config is read as it ran.
    train(_tiny(iterations=1, eval_every=1), tmp_path)
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=True)
    del state["config"]["sampler_options"]["diversity"]
    torch.save(state, tmp_path / "checkpoint.pt")
    with pytest.raises(ValueError, match="sampler_options"):
        train(_tiny(iterations=2, eval_every=1), tmp_path, resume=True)
    resumed = _tiny(iterations=2, eval_every=1, sampler_options={"diversity": "log_distance"})
    train(resumed, tmp_path, resume=True)


def test_updates_per_success_caps_the_policy_gradient_steps(tmp_path):
    run = {**LEARNING, "seed": SEEDS_WITH_A_SUCCESS["atr"], "gradient_steps": 3}
    free = train(_tiny(**run), tmp_path / "free")
    capped = train(_tiny(**run, updates_per_success=1.0), tmp_path / "capped")
    assert free.train_successes == capped.train_successes > 0
    steps = {name: torch.load(tmp_path / name / "checkpoint.pt", weights_only=True)["updates"]
             for name in ("free", "capped")}
    # Uncapped: every iteration from the first success on takes all three steps.
    assert steps["free"] % 3 == 0 and steps["free"] >= 3
    assert 0 < steps["capped"] <= capped.train_successes < steps["free"]


def test_updates_per_success_must_be_positive():
    with pytest.raises(ValueError, match="updates_per_success"):
        _tiny(updates_per_success=0).validate()


@pytest.mark.slow
def test_bootstrap_recipe_raises_the_place_onto_success_rate(tmp_path):
    # The small-budget recipe of benchmarks/skill_learning_bootstrap.yaml, 300 steps: the
    # deterministic policy ends above the untrained one on the same evaluation episodes
    # (measured, seed 0: problems 0.55 -> 0.90, sampled 0.83 -> 0.93 at 250 steps).
    from pathlib import Path

    config = TrainConfig.from_yaml(Path(__file__).resolve().parents[1] / "benchmarks"
                                   / "skill_learning_bootstrap.yaml")
    for key, value in {"skill": "place-onto", "sampler": "uniform", "iterations": 300,
                       "eval_every": 300, "eval_episodes": 20, "eval_sampled_episodes": 30,
                       "seed": 0, "log_every": 0}.items():
        setattr(config, key, value)
    curve = train(config, tmp_path).curve
    start, end = curve[0], curve[-1]
    assert end["problem_success"] + end["sampled_success"] > (
        start["problem_success"] + start["sampled_success"])
    assert end["sampled_success"] >= start["sampled_success"]


def test_a_collector_process_collects_the_episode_this_process_would(tmp_path):
    from atr_tamp.collect import CollectorProcess, Job, policy_weights, run_episode
    from atr_tamp.policy import PointCloudPolicy, PolicyConfig
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.tasks import sample_task

    torch.manual_seed(0)
    policies = [PointCloudPolicy("place-onto", 16, PolicyConfig()) for _ in range(2)]
    rng = np.random.default_rng(5)
    jobs = [Job(sample_task("place-onto", rng), env_seed=11 + k, warm=k == 0, action_seed=7 + k)
            for k in range(3)]
    acting = [policies[0], policies[1], policies[1]]  # the last job sends no weights
    env = SkillEnv("place-onto", points_per_object=16)
    try:
        here = [run_episode(env, policy, job, torch.Generator().manual_seed(job.action_seed))
                for policy, job in zip(acting, jobs, strict=True)]
        # The two policies act differently: an episode run with the wrong one would show.
        other = run_episode(env, policies[0], jobs[1], torch.Generator().manual_seed(8))
        assert not np.array_equal(other.action, here[1].action)
    finally:
        env.close()
    with CollectorProcess("place-onto", 16, PolicyConfig()) as collector:
        # Two jobs in flight, each with its own weights, the second sent while the first
        # runs; a third waits for a result.
        collector.submit(jobs[0], policy_weights(policies[0]))
        collector.submit(jobs[1], policy_weights(policies[1]))
        with pytest.raises(RuntimeError, match="in flight"):
            collector.submit(jobs[2])
        there = [collector.result()]
        collector.submit(jobs[2])
        there += [collector.result(), collector.result()]
    for a, b in zip(here, there, strict=True):
        assert a.reward == b.reward and a.error == b.error
        np.testing.assert_array_equal(a.action, b.action)
        for key in ("points", "mask", "targets", "scene"):
            np.testing.assert_array_equal(a.obs[key], b.obs[key])
    # The warm-up job acted with the heuristic, the other with the policy's noise.
    assert not np.array_equal(here[0].action, here[1].action)


@pytest.mark.parametrize("ahead", [True, False])
def test_resume_with_a_collector_process_gives_the_same_policy(tmp_path, ahead):
    # Seed 6 is one whose six tiny iterations include a success with a collector (its
    # tasks differ from those of the same seed without one: the lag changes proposals).
    run = {**LEARNING, "seed": 6, "collect_workers": 1, "collect_ahead": ahead}
    straight = train(_tiny(**run), tmp_path / "straight")
    assert straight.train_successes > 0 and straight.timings["wait"] > 0
    train(_tiny(iterations=3, **run), tmp_path / "split")
    train(_tiny(**run), tmp_path / "split", resume=True)
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=True)
    b = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=True)
    assert a["updates"] > 0
    for key, value in a["policy"].items():
        torch.testing.assert_close(value, b["policy"][key], rtol=0, atol=0)
    assert (a["replay"]["action"] == b["replay"]["action"]).all()


def test_physics_hz_sets_the_rate_of_every_world_of_a_run(tmp_path):
    from atr_tamp.collect import CollectorProcess, Job, run_episode
    from atr_tamp.policy import PointCloudPolicy, PolicyConfig
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.sim.tasks import sample_task

    policy = PointCloudPolicy("place-onto", 16, PolicyConfig())
    job = Job(sample_task("place-onto", np.random.default_rng(5)), env_seed=11, warm=True)
    here = {}
    for hz in (240, 120):
        env = SkillEnv("place-onto", points_per_object=16, physics_hz=hz)
        try:
            assert env.world.physics_hz == hz
            here[hz] = run_episode(env, policy, job, torch.Generator().manual_seed(0))
        finally:
            env.close()
    # The scene settles in other steps at another rate, so the clouds differ.
    assert not np.array_equal(here[240].obs["points"], here[120].obs["points"])
    with CollectorProcess("place-onto", 16, PolicyConfig(), physics_hz=120) as collector:
        collector.submit(job)
        np.testing.assert_array_equal(collector.result().obs["points"], here[120].obs["points"])
    # train() builds its worlds at the run's rate: the scripted warm-up's successes differ.
    stored = {}
    for hz in (240, 120):
        run = _tiny(iterations=2, **{**LEARNING, "scripted_warmup_iterations": 2},
                    p_generator=1.0, physics_hz=hz)
        assert train(run, tmp_path / str(hz)).train_successes > 0
        checkpoint = torch.load(tmp_path / str(hz) / "checkpoint.pt", weights_only=True)
        stored[hz] = checkpoint["replay"]["points"]
    assert not torch.equal(torch.as_tensor(stored[240]), torch.as_tensor(stored[120]))
    with pytest.raises(ValueError, match="physics_hz"):
        _tiny(physics_hz=0).validate()
    assert TrainConfig.from_dict({"physics_hz": 120}).physics_hz == 120


def test_bf16_winner_search_learns_a_different_policy_from_the_same_run(tmp_path):
    weights = {}
    for search in ("float32", "bfloat16"):
        run = _tiny(iterations=3, **LEARNING, p_generator=1.0, winner_search=search)
        result = train(run, tmp_path / search)
        assert result.train_successes > 0
        weights[search] = torch.load(tmp_path / search / "policy.pt",
                                     weights_only=True)["state_dict"]
    # Near-ties go another way in bf16: the learning steps, and so the weights, differ a little.
    first = weights["float32"]["point_mlp.0.weight"]
    second = weights["bfloat16"]["point_mlp.0.weight"]
    assert not torch.equal(first, second)
    assert (first - second).abs().mean() < 1e-4  # Adam's steps are 3e-4 each
    with pytest.raises(ValueError, match="winner_search"):
        _tiny(winner_search="float16").validate()


def test_collect_workers_is_0_or_1():
    with pytest.raises(ValueError, match="collect_workers"):
        _tiny(collect_workers=2).validate()


def test_settings_override_the_config_and_name_what_is_wrong():
    config = TrainConfig(iterations=5).with_settings(
        ["policy.components=4", "learning_rate=1e-4", "updates_per_success=null",
         "policy.head_widths=[32, 16]"])
    assert config.iterations == 5 and config.learning_rate == 1e-4
    assert config.policy.components == 4 and config.policy.head_widths == (32, 16)
    assert config.updates_per_success is None
    # YAML 1.1 reads 1e-4 as a string; a float field takes it as the number.
    assert TrainConfig.from_dict({"learning_rate": "1e-4"}).learning_rate == 1e-4
    with pytest.raises(ValueError, match="learning_rate must be a number"):
        TrainConfig.from_dict({"learning_rate": "fast"})
    for bad, message in (("iterations", "KEY=VALUE"), ("policy.compnents=2", "compnents"),
                         ("seed.x=1", "not a nested"), ("learning_rat=1", "learning_rat")):
        with pytest.raises(ValueError, match=message):
            TrainConfig().with_settings([bad])


def test_cli_set_reaches_the_saved_config(tmp_path, capsys):
    out = tmp_path / "run"
    assert train_main(["--skill", "place-onto", "--iterations", "1", "--out", str(out),
                       "--quiet", *TINY, "--set", "policy.components=2",
                       "--set", "sampler_batch=8"]) == 0
    saved = TrainConfig.from_yaml(out / "config.yaml")
    assert saved.policy.components == 2 and saved.sampler_batch == 8
    assert train_main(["--out", str(out), "--set", "nope=1"]) == 2
    assert "nope" in capsys.readouterr().err


_FAULT_PROBE = """
import resource, torch
from atr_tamp.memory import keep_freed_memory

def faults_of_a_large_tensor():
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    torch.ones(16 * 1024 * 1024)  # 64 MiB, freed at once
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

if KEEP:
    assert keep_freed_memory() is True
print(sum([faults_of_a_large_tensor() for _ in range(24)][16:]))
"""


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_freed_memory_is_reused_without_page_faults():
    def faults(keep: bool) -> int:
        # A fresh interpreter, as atr-train's: the probe sees no other test's heap.
        probe = f"KEEP = {keep}\n" + _FAULT_PROBE
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                              check=True)
        return int(done.stdout.split()[-1])

    # Fresh pages fault 16384 times a tensor (4 KiB each); the last eight of 24
    # allocations fault every time without the setting, and hardly at all with it. With
    # it, the first few may still fault: torch's aligned allocations need a little more
    # than one freed block until a few freed blocks have merged (measured: up to the
    # seventh, depending on where the heap starts), as in a training run's first steps.
    assert faults(keep=False) > 8 * 16000
    assert faults(keep=True) < 1000


def test_a_folder_with_a_run_is_kept_unless_resumed_or_overwritten(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["--skill", "place-onto", "--iterations", "2", "--eval-every", "2", "--out",
            str(out), "--quiet", *TINY]
    assert train_main(args) == 0
    before = (out / "checkpoint.pt").read_bytes()
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert train_main(args) == 2
    err = capsys.readouterr().err
    assert "is not empty" in err and "--resume" in err and "--overwrite" in err
    assert (out / "checkpoint.pt").read_bytes() == before
    assert train_main([*args, "--overwrite", "--seed", "5"]) == 0
    assert (out / "checkpoint.pt").read_bytes() != before
    assert (out / "notes.txt").read_text() == "mine"  # only the run's own files go
    with pytest.raises(SystemExit):
        train_main([*args, "--overwrite", "--resume"])


def test_the_skill_is_required_and_help_lists_the_registered_ones(tmp_path, capsys):
    assert train_main(["--out", str(tmp_path / "run")]) == 2
    assert "no skill to train" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train_main(["--help"])
    assert "place-onto" in capsys.readouterr().out


def test_the_wide_suite_is_evaluated_when_asked_and_reported_as_its_own_column(
        tmp_path, monkeypatch):
    """The curve's wide_success is the run's policy's rate on the suite's first tasks."""
    from atr_tamp.policy import load_policy
    from atr_tamp.sim.env import SkillEnv
    from atr_tamp.suites import wide_episodes
    from atr_tamp.sweep_report import curve_tables, read_curve

    monkeypatch.setenv("ATR_TAMP_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "run"
    result = train(_tiny(iterations=3, eval_wide_episodes=3), out)
    rows = read_curve(out)
    assert all(0.0 <= row["wide_success"] <= 1.0 for row in rows)
    assert result.to_json()["wide_success"] == rows[-1]["wide_success"]
    policy = load_policy(out / "policy.pt", "place-onto")
    env = SkillEnv("place-onto", points_per_object=16, layout=policy.layout)
    rewards = []
    for episode in wide_episodes("place-onto", 3):
        observation, _ = env.reset(seed=episode.seed, options={"task": episode.task})
        rewards.append(env.execute(policy.act(observation, deterministic=True))[0])
    env.close()
    assert rows[-1]["wide_success"] == pytest.approx(np.mean(rewards))
    # The report gains the wide columns for runs that have them, and only then.
    assert "Wide: start" in "\n".join(curve_tables({("place-onto", "atr"): [out]}))
    plain = tmp_path / "plain"
    train(_tiny(iterations=3), plain)
    assert np.isnan(read_curve(plain)[-1]["wide_success"])
    assert "Wide" not in "\n".join(curve_tables({("place-onto", "atr"): [plain]}))
    with pytest.raises(ValueError, match="eval_wide_episodes must not be negative"):
        _tiny(eval_wide_episodes=-1).validate()
