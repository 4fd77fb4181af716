import json

import numpy as np
import pytest
from typer.testing import CliRunner

from robomodel.cli import app
from robomodel.robots import load

runner = CliRunner()


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory):
    """generate -> preprocess -> train (pose loss) on a small set, once for the module."""
    tmp = tmp_path_factory.mktemp("ik")
    csv = tmp / "fk.csv"
    result = runner.invoke(
        app, ["ik", "generate", "--samples", "1500", "--seed", "1", "--out", str(csv)]
    )
    assert result.exit_code == 0, result.output
    data = tmp / "data"
    result = runner.invoke(
        app, ["ik", "preprocess", str(csv), "--out", str(data), "--curriculum", "3"]
    )
    assert result.exit_code == 0, result.output
    model = tmp / "ik.npz"
    args = ["ik", "train", "--data", str(data), "--save", str(model), "--epochs", "4"]
    args += ["--lr", "3e-3", "--loss", "joint+pose", "--params", "{units: 32}", "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return tmp, csv, data, model


def test_generate_writes_filtered_samples_with_a_header(pipeline):
    _, csv, _, _ = pipeline
    header = csv.read_text().split("\n", 1)[0].split(",")
    robot = load("tiago-arm")
    assert header == [*robot.joint_names, "x", "y", "z", "qx", "qy", "qz", "qw"]
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    q, pose = table[:, :7], table[:, 7:]
    assert len(q) == 1500 and np.all(pose[:, 2] >= 0.3)
    assert np.all(q >= robot.limits.lower + 0.2 - 1e-12)
    shoulder = robot.position(np.zeros(7), "arm_1_link")
    assert np.all(np.linalg.norm(pose[:, :3] - shoulder, axis=1) <= 0.8)
    np.testing.assert_allclose(robot.fk(q).position, pose[:, :3], atol=1e-12)


def test_preprocess_writes_an_invertible_split_and_nested_curricula(pipeline):
    from robomodel.data.encodings import encode
    from robomodel.data.preprocess import affine_from_statistics, read_statistics

    _, _, data, _ = pipeline
    settings = json.loads((data / "preprocess.json").read_text())
    sizes = settings["sizes"]
    assert (
        sizes["train"] + sizes["validation"] + sizes["test"]
        == 1500 - settings["duplicates_removed"]
    )
    stats = read_statistics(data / "statistics.yaml")
    center, scale = affine_from_statistics("robust", stats, settings["input_columns"])
    X, pose = np.load(data / "X_test.npy"), np.load(data / "pose_test.npy")
    np.testing.assert_allclose(X * scale + center, encode(pose, "quaternion"), atol=1e-12)
    parts = [np.load(data / f"curriculum_{i}.npy") for i in range(3)]
    assert [len(p) for p in parts] == sorted(len(p) for p in parts)
    assert set(parts[0]) <= set(parts[1]) <= set(parts[2]) == set(range(sizes["train"]))


def test_solve_one_pose_and_a_csv_of_poses(pipeline, tmp_path):
    _, csv, _, model = pipeline
    table = np.loadtxt(csv, delimiter=",", skiprows=1)[:5]
    pose = ",".join(f"{v:.12f}" for v in table[0, 7:])
    result = runner.invoke(app, ["ik", "solve", "--pose", pose, "--solver", f"hybrid:{model}"])
    assert result.exit_code == 0, result.output
    out = tmp_path / "q.csv"
    args = ["ik", "solve", "--poses", str(csv), "--solver", "batch", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    solved = np.loadtxt(out, delimiter=",", skiprows=1)
    assert len(solved) == 1500 and np.mean(solved[:, 7] <= 1e-5) > 0.95
    bad = runner.invoke(app, ["ik", "solve", "--pose", "1,2,3", "--solver", "batch"])
    assert bad.exit_code == 1 and "7 numbers" in bad.output


def test_learned_seeds_lower_the_failures_of_nr_and_lm(pipeline, tmp_path):
    from robomodel.bench.studies.ik_bench import run_ik_bench

    _, _, _, model = pipeline
    solvers = ["nr", f"nr:learned:{model}", "lm", f"lm:learned:{model}"]
    records = run_ik_bench("tiago-arm", 25, 5, solvers, tmp_path)
    failures = {r["solver"]: r["value"] for r in records if r["metric"] == "failures"}
    assert failures[f"nr:learned:{model}"] < failures["nr"]
    assert failures[f"lm:learned:{model}"] <= failures["lm"]


def test_two_workers_solve_the_same_poses(pipeline, tmp_path):
    from robomodel.bench.studies.ik_bench import run_ik_bench

    _, _, _, model = pipeline
    records = run_ik_bench("tiago-arm", 60, 2, [f"hybrid:{model}"], tmp_path, workers=2)
    rate = next(r for r in records if r["metric"] == "success_rate")
    assert rate["workers"] == 2 and rate["value"] >= 0.95


def test_ikpy_runs_beside_ours_on_the_same_poses(tmp_path):
    pytest.importorskip("ikpy")
    from robomodel.bench.studies.ik_bench import run_ik_bench

    records = run_ik_bench("tiago-arm", 10, 3, ["batch", "ikpy"], tmp_path, ikpy_poses=6)
    loose = {r["solver"]: r for r in records if r["metric"] == "success_rate_1mm"}
    assert loose["ikpy"]["n_poses"] == 6 and loose["ikpy"]["value"] >= 0.5


@pytest.mark.parametrize("damage", ["settings-not-json", "settings-list", "object-array", "index"])
def test_train_on_a_damaged_preprocess_folder_is_one_named_error(tmp_path, damage):
    folder = tmp_path / "prep"
    folder.mkdir()
    settings = {"curriculum": 1, "encoding": "quaternion", "scaler": "none"}
    for name in ("train", "validation", "test"):
        np.save(folder / f"Y_{name}.npy", np.zeros((4, 7)))
        np.save(folder / f"pose_{name}.npy", np.zeros((4, 7)))
    np.save(folder / "curriculum_0.npy", np.arange(4))
    text = json.dumps(settings)
    if damage == "settings-not-json":
        text = "not json"
    elif damage == "settings-list":
        text = "[1, 2]"
    elif damage == "object-array":
        np.save(folder / "Y_train.npy", np.array([{"a": 1}] * 4, dtype=object), allow_pickle=True)
    else:
        np.save(folder / "curriculum_0.npy", np.array([0, 99]))
    (folder / "preprocess.json").write_text(text)
    args = ["ik", "train", "--data", str(folder), "--save", str(tmp_path / "m.npz")]
    result = runner.invoke(app, args, terminal_width=300)
    assert result.exit_code == 1, result.output
    assert "error:" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "m.npz").exists()


def test_ik_bench_passes_the_engine_options_and_warns_when_timings_compete(tmp_path, monkeypatch):
    from robomodel.bench.engine import RunSummary

    calls = []

    def fake_run(study, out, **kwargs):
        calls.append({"study": study, **kwargs})
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.md").write_text("# ik\n")
        return RunSummary(records=[])

    monkeypatch.setattr("robomodel.bench.engine.run", fake_run)
    args = ["ik", "bench", "--poses", "7", "--solvers", "batch,lm", "--out", str(tmp_path)]
    engine = ["--engine", "ray", "--address", "ray://head:10001", "--jobs", "3"]
    result = runner.invoke(app, [*args, *engine, "--no-resume", "--fail-fast", "--quiet"])
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert (call["engine"], call["address"], call["jobs"]) == ("ray", "ray://head:10001", 3)
    assert (call["resume"], call["fail_fast"], call["show_progress"]) == (False, True, False)
    assert call["study"].spec.solvers == ("batch", "lm") and call["study"].spec.n_poses == 7
    assert "timings compete" in result.output
    alone = runner.invoke(app, [*args, "--quiet"])  # one at a time, the default: no note
    assert alone.exit_code == 0 and "compete" not in alone.output
    assert calls[-1]["jobs"] == 1 and calls[-1]["engine"] == "local"


def test_ik_bench_exits_1_when_a_solver_fails_and_reports_the_others(tmp_path):
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"not a model")
    out = tmp_path / "out"
    args = ["ik", "bench", "--poses", "4", "--solvers", f"hybrid:{broken},batch"]
    result = runner.invoke(app, [*args, "--out", str(out), "--quiet"], terminal_width=300)
    assert result.exit_code == 1
    assert "| batch | 1 | 4 |" in result.output and "1 cells failed" in result.output
    again = runner.invoke(app, [*args, "--out", str(out), "--quiet"], terminal_width=300)
    assert again.exit_code == 1  # batch from the store, the broken model tried again
    assert json.loads((out / "spec.json").read_text())["cells"]["skipped"] == 1
