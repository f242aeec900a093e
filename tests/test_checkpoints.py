import dataclasses
import hashlib
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from atr_tamp.checkpoints import CheckpointError, as_array, load_checkpoint, save_checkpoint
from atr_tamp.scene_graph import TaskVectorLayout

pytestmark = pytest.mark.usefixtures("torch_single_thread")
LEGACY_RUN = Path(__file__).parent / "data" / "legacy_run"


class ShellCommand:
    """Unpickling this runs a shell command: what a crafted checkpoint would carry."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def _crafted(path: Path, marker: Path, **beside) -> Path:
    torch.save({"config": {}, "payload": ShellCommand(marker), **beside}, path)
    return path


def test_a_crafted_pickle_is_refused_without_running(tmp_path):
    marker = tmp_path / "ran"
    path = _crafted(tmp_path / "checkpoint.pt", marker)
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt: refused: .*system.*nothing in "
                                              r"it was run"):
        load_checkpoint(path)
    assert not marker.exists()
    # The same payload beside the numpy arrays that earlier checkpoints held.
    path = _crafted(tmp_path / "mixed.pt", marker, arrays=np.zeros(3))
    with pytest.raises(CheckpointError, match="refused"):
        load_checkpoint(path)
    assert not marker.exists()
    # Unpickled the unsafe way, it would have run.
    torch.load(path, weights_only=False)
    assert marker.exists()


def test_train_resume_and_eval_refuse_a_crafted_checkpoint(tmp_path, capsys):
    from atr_tamp.eval_cli import eval_main
    from atr_tamp.train_cli import train_main

    marker = tmp_path / "ran"
    run = tmp_path / "run"
    run.mkdir()
    _crafted(run / "checkpoint.pt", marker)
    assert train_main(["--skill", "place-onto", "--out", str(run), "--resume"]) == 2
    assert "checkpoint.pt: refused" in capsys.readouterr().err
    assert eval_main(["--skill", "place-onto", "--policy", "learned", "--checkpoint",
                      str(run / "checkpoint.pt"), "--episodes", "1"]) == 2
    assert "checkpoint.pt: refused" in capsys.readouterr().err
    assert not marker.exists()


def test_save_refuses_what_the_safe_loader_would_and_keeps_array_types(tmp_path):
    with pytest.raises(TypeError, match=r"the checkpoint\['a'\]\[1\] is a builtins.object"):
        save_checkpoint({"a": [1, object()]}, tmp_path / "bad.pt")
    assert not list(tmp_path.iterdir())
    arrays = {name: (np.arange(6) % 2).astype(name).reshape(2, 3)
              for name in ("float32", "float64", "int8", "int64", "uint32", "bool")}
    state = {"arrays": arrays, "scalar": np.float32(0.5), "rng": np.random.get_state(),
             "nested": ({"x": 1},), "none": None}
    path = save_checkpoint(state, tmp_path / "ok.pt")
    loaded = torch.load(path, weights_only=True)
    for name, array in arrays.items():
        back = as_array(loaded["arrays"][name])
        assert back.dtype == array.dtype and (back == array).all()
    assert loaded["scalar"] == 0.5 and loaded["nested"] == ({"x": 1},)
    np.random.set_state(loaded["rng"])
    drawn = np.random.rand(3)
    np.random.set_state(state["rng"])
    assert (np.random.rand(3) == drawn).all()


@pytest.mark.parametrize("content, reason", [
    (b"", "not a readable checkpoint"),
    (b"hello world, not a checkpoint", "not a readable checkpoint"),
    ("truncated", "not a readable checkpoint"),
    ("list", "holds a list, not a mapping"),
    ("no keys", "no config, iteration"),
])
def test_broken_and_foreign_files_name_the_file_and_the_fault(tmp_path, content, reason):
    path = tmp_path / "checkpoint.pt"
    if content == "truncated":
        save_checkpoint({"weights": torch.zeros(1000)}, path)
        path.write_bytes(path.read_bytes()[:2000])
    elif content == "list":
        torch.save([1, 2], path)
    elif content == "no keys":
        save_checkpoint({"weights": torch.zeros(3)}, path)
    else:
        path.write_bytes(content)
    with pytest.raises(CheckpointError, match=reason) as error:
        load_checkpoint(path, required=("config", "iteration"))
    assert str(path) in str(error.value)


def test_train_resume_of_a_broken_checkpoint_exits_2_naming_it(tmp_path, capsys):
    from atr_tamp.train_cli import train_main

    run = tmp_path / "run"
    run.mkdir()
    (run / "checkpoint.pt").write_bytes(b"\x00" * 100)
    assert train_main(["--skill", "place-onto", "--out", str(run), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'checkpoint.pt'}: not a readable checkpoint" in err
    assert "Traceback" not in err


def _legacy_config(tmp_path, iterations):
    from atr_tamp.train import TrainConfig

    config = TrainConfig.from_yaml(LEGACY_RUN / "config.yaml", saved=True)  # the run's own
    return dataclasses.replace(config, iterations=iterations)


def test_a_checkpoint_of_the_earlier_format_loads_and_resumes_exactly(tmp_path):
    """The fixture is a 3-iteration run written before checkpoints held only tensors.

    It held numpy arrays and a TaskVectorLayout object; it loads through the safe loader
    with just those allowed, and resumed to 6 iterations it gives the policy that the
    code which wrote it gave when it ran the 6 iterations uninterrupted (its weights'
    digest, recorded then), with that run's skill codes.
    """
    from atr_tamp.train import train

    assert set(torch.serialization.get_unsafe_globals_in_checkpoint(
        LEGACY_RUN / "checkpoint.pt")) >= {"numpy.ndarray",
                                            "atr_tamp.scene_graph.TaskVectorLayout"}
    state = load_checkpoint(LEGACY_RUN / "checkpoint.pt")
    codes = ("place-onto", "place-nextto", "push-under", "pull-with")
    assert TaskVectorLayout.from_dict(state["sampler"]["layout"]) == TaskVectorLayout(
        skills=codes)
    resumed = tmp_path / "resumed"
    shutil.copytree(LEGACY_RUN, resumed)
    train(_legacy_config(tmp_path, 6), resumed, resume=True)
    after = load_checkpoint(resumed / "checkpoint.pt")
    assert after["iteration"] == 6 and after["train_successes"] == 1 and after["updates"] == 4
    digest = hashlib.sha256()
    for key in sorted(after["policy"]):
        digest.update(after["policy"][key].numpy().tobytes())
    assert digest.hexdigest()[:16] == "09e4b46200f6bd20"
    # It keeps the run's skill codes, and what it writes now needs only the safe loader.
    assert TaskVectorLayout.from_dict(after["layout"]).skills == codes
    assert torch.serialization.get_unsafe_globals_in_checkpoint(resumed / "checkpoint.pt") == []
