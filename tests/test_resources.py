import zipfile
from pathlib import Path

import pytest
from conftest import BUILTIN_SKILLS, REPO

from atr_tamp import resources
from atr_tamp.cli import plan_main
from atr_tamp.eval_cli import eval_main
from atr_tamp.pddl import load_domain
from atr_tamp.vocabulary import default_domain_path


def test_the_shipped_domain_is_a_real_file_that_parses():
    path = resources.domain_path()
    assert isinstance(path, Path) and path.is_file()
    assert path.read_bytes() == (REPO / "domains" / "tabletop.pddl").read_bytes()
    domain = load_domain(path)
    assert {"place-onto", "place-nextto", "push-under", "pull-with"} <= set(domain.actions)


def test_the_problem_folders_hold_the_shipped_problems():
    assert (resources.problems_dir() / "salt_in_container.pddl").is_file()
    for skill in BUILTIN_SKILLS:
        folder = resources.single_step_dir(skill)
        assert sorted(p.name for p in folder.glob("*.pddl")) == sorted(
            p.name for p in (REPO / "problems" / "single_step" / skill).glob("*.pddl"))
    assert not resources.single_step_dir("no-such-skill").exists()


def test_shipped_problem_names():
    names = resources.shipped_problems()
    assert names[:3] == ["milk_beside_sugar", "salt_in_container", "unstack_and_store"]
    assert "single_step/place-onto/cream_onto_sugar" in names
    assert all(resources.resolve_problem(name).is_file() for name in names)


def test_training_configs_are_shipped():
    assert resources.training_config("training_pull_with").read_bytes() == (
        REPO / "skills" / "training_pull_with.yaml").read_bytes()
    assert resources.training_config("training_place_onto.yaml").name == (
        "training_place_onto.yaml")
    with pytest.raises(FileNotFoundError, match="training_place_onto"):
        resources.training_config("nope")


@pytest.mark.parametrize("argument", ["salt_in_container", "salt_in_container.pddl",
                                      "problems/salt_in_container.pddl"])
def test_a_shipped_problem_by_name(argument, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    expected = resources.problems_dir() / "salt_in_container.pddl"
    assert resources.resolve_problem(argument) == expected
    assert expected.read_bytes() == (REPO / "problems" / "salt_in_container.pddl").read_bytes()


def test_a_single_step_problem_by_relative_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resources.resolve_problem("single_step/place-onto/cream_onto_sugar") == (
        resources.single_step_dir("place-onto") / "cream_onto_sugar.pddl")


def test_an_existing_path_wins(tmp_path, monkeypatch):
    local = tmp_path / "salt_in_container.pddl"
    local.write_text("(define (problem mine) (:domain tabletop))")
    monkeypatch.chdir(tmp_path)
    assert resources.resolve_problem("salt_in_container.pddl") == Path("salt_in_container.pddl")
    assert resources.resolve_problem(str(local)) == local
    assert resources.resolve_problem(local) == local
    # Without the suffix the argument names no file here, so the shipped problem answers.
    assert resources.resolve_problem("salt_in_container") == (
        resources.problems_dir() / "salt_in_container.pddl")


@pytest.mark.parametrize("argument", ["salt_in_contianer", "nope/salt_in_container.pddl",
                                      "../problems/salt_in_container", "/no/such/file.pddl"])
def test_an_unknown_name_lists_the_shipped_ones(argument, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FileNotFoundError) as error:
        resources.resolve_problem(argument)
    message = str(error.value)
    assert argument in message and "\n" not in message
    for name in ("milk_beside_sugar", "salt_in_container", "unstack_and_store", "place-onto"):
        assert name in message


def test_an_unknown_single_step_name_lists_that_skills_problems():
    with pytest.raises(FileNotFoundError, match="cream_onto_sugar, milk_off_rack"):
        resources.resolve_problem("single_step/place-onto/cream")


def test_a_zipped_resource_is_copied_to_disk(tmp_path):
    archive = tmp_path / "data.zip"
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.writestr("problems/a.pddl", "(a)")
        zipped.writestr("problems/single_step/s/b.pddl", "(b)")
    root = zipfile.Path(archive, "problems/")
    folder = resources._on_disk(root)
    assert folder.is_dir() and (folder / "a.pddl").read_text() == "(a)"
    assert (folder / "single_step" / "s" / "b.pddl").read_text() == "(b)"
    file = resources._on_disk(zipfile.Path(archive, "problems/a.pddl"))
    assert file.is_file() and file.read_text() == "(a)"


def test_the_local_domain_wins_else_the_shipped_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert default_domain_path() == resources.domain_path()
    (tmp_path / "domains").mkdir()
    (tmp_path / "domains" / "tabletop.pddl").write_text("(define (domain tabletop))")
    assert default_domain_path() == Path("domains/tabletop.pddl")


def test_atr_plan_names_a_shipped_problem_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert plan_main(["--symbolic", "salt_in_container"]) == 0
    out = capsys.readouterr().out
    assert "Plan for salt-in-container: 3 steps" in out
    assert "1. pull-with(salt, hook)" in out


def test_atr_plan_and_atr_eval_refuse_an_unknown_name_with_exit_2(tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.chdir(tmp_path)
    assert plan_main(["--symbolic", "salt_in_contianer"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("atr-plan: error: no problem file salt_in_contianer")
    assert "salt_in_container" in err and len(err.strip().splitlines()) == 1
    assert eval_main(["salt_in_contianer", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("atr-eval: error: no problem file salt_in_contianer")
    assert len(err.strip().splitlines()) == 1
