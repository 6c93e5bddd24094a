import errno
import json
import socket
import subprocess
import sys
import threading
import time

import pytest

from pipeline import dag, experiments, runner
from pipeline.cli import main
from pipeline.executors import DebugExecutor
from pipeline.jobs import EVAL, TRAIN
from pipeline.store import Lock, LockError
from tests.pipeline.conftest import TINY_EXPERIMENT

ONE_RUN = {**TINY_EXPERIMENT, "cells": TINY_EXPERIMENT["cells"][:1], "references": []}


def folders(store):
    return ["--results", str(store.root), "--figures", str(store.figures)]


def test_a_damaged_evaluation_is_named_and_recomputed(configs, store):
    configs("tiny", ONE_RUN)
    experiment = experiments.load("tiny")
    runner.run(experiment, store, DebugExecutor())
    node = next(n for n in dag.build(experiment) if n.kind == EVAL)
    good = json.loads(store.eval_path(node.key).read_text())
    store.eval_path(node.key).write_text('{"returns": [1.0], "mean": ')  # cut short
    rows = {n.key: (state, reason) for n, state, reason in runner.plan(experiment, store)}
    assert rows[node.key][0] == "to run"
    assert rows[node.key][1].startswith(f"damaged output, recomputed: {store.eval_path(node.key)} is not valid JSON")
    store.write_status(node.key, state="done")
    store.status_path(node.key).write_text("{")  # an unreadable status is advisory: ignored
    assert store.read_status(node.key) == {}
    runner.run(experiment, store, DebugExecutor())
    assert json.loads(store.eval_path(node.key).read_text()) == good


def test_damaged_aggregates_are_named_before_anything_is_written(configs, store, capsys):
    configs("tiny", ONE_RUN)
    assert main(["run", "tiny", "--executor", "debug", *folders(store)]) == 0
    long_csv = store.experiment_dir("tiny") / "long.csv"
    long_csv.write_text('experiment,cell\n"unclosed,1\n')
    before = {p: p.read_bytes() for p in store.figure_dir("tiny").iterdir()}
    assert main(["figures", "tiny", *folders(store)]) == 2
    err = capsys.readouterr().err
    assert f"{long_csv} is damaged" in err and "git checkout --" in err
    assert {p: p.read_bytes() for p in store.figure_dir("tiny").iterdir()} == before


def test_an_unwritable_results_folder_fails_before_any_work(configs, store, monkeypatch, capsys):
    import tia.rundir

    configs("tiny", ONE_RUN)
    real = tia.rundir.tempfile.mkstemp

    def read_only(*args, dir=None, **kwargs):
        if str(dir).startswith(str(store.root)):
            raise PermissionError(errno.EACCES, "Permission denied", str(dir))
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(tia.rundir.tempfile, "mkstemp", read_only)
    assert main(["run", "tiny", "--executor", "debug", *folders(store)]) == 2
    err = capsys.readouterr().err
    assert f"cannot write to {store.root}: {store.root}: Permission denied. Make the folder writable" in err
    assert not list(store.root.rglob("*.json")) and not store.figures.exists()


def test_a_stale_lock_of_a_dead_local_process_is_broken(store):
    path = store.lock_path("stage")
    held = Lock(path)
    assert held.acquire()  # the flock stays held, as on a network file system that lost its client
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    path.write_text(json.dumps({"host": socket.gethostname(), "pid": dead.pid, "since": time.time()}))
    lock = Lock(path)
    assert lock.is_held_elsewhere() and lock.is_stale()
    assert lock.acquire()
    assert json.loads(path.read_text())["pid"] != dead.pid
    lock.release()
    held.release()


def test_a_lock_held_from_another_host_is_described_and_waited_for(configs, store):
    configs("tiny", ONE_RUN)
    experiment = experiments.load("tiny")
    train = next(n for n in dag.build(experiment) if n.kind == TRAIN)
    holder = Lock(store.lock_path(train.key))
    assert holder.acquire()
    store.lock_path(train.key).write_text(json.dumps({"host": "node-gone", "pid": 4242, "since": time.time()}))
    rows = {n.key: (state, reason) for n, state, reason in runner.plan(experiment, store)}
    assert rows[train.key][0] == "running"
    assert rows[train.key][1].startswith("by pid 4242 on node-gone since ")
    assert rows[train.key][1].endswith(f"if that host is down, delete {store.lock_path(train.key)}")

    import io

    from pipeline.progress import Progress

    stream = io.StringIO()
    original = Progress.__init__
    Progress.__init__ = lambda self, *a, **k: original(self, *a, **{**k, "stream": stream, "interactive": False})
    try:
        result = {}
        thread = threading.Thread(target=lambda: result.update(runner.run(experiment, store, DebugExecutor())))
        thread.start()
        deadline = time.time() + 60
        while "wait" not in stream.getvalue() and time.time() < deadline:
            time.sleep(0.05)
        assert "locked by pid 4242 on node-gone" in stream.getvalue()
        assert stream.getvalue().count("[pipeline] wait") == 1  # said once, not every poll
        holder.release()  # the other host finished (or its lock was deleted)
        thread.join(timeout=120)
    finally:
        Progress.__init__ = original
    assert result["failed"] == {} and result["done"] == result["total"]


def test_a_file_system_without_locks_is_named(store, monkeypatch):
    import pipeline.store

    def no_locks(fd, operation):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(pipeline.store.fcntl, "flock", no_locks)
    with pytest.raises(LockError, match="does not support file locks; pass --results <folder> on a local disk"):
        Lock(store.lock_path("stage")).acquire()


def test_rendering_waits_for_another_process_rendering_the_same_experiment(configs, store, capsys):
    from pipeline.cli import render

    configs("tiny", ONE_RUN)
    experiment = experiments.load("tiny")
    runner.run(experiment, store, DebugExecutor())
    holder = store.render_lock("tiny")
    assert holder.acquire()  # another pipeline, midway through writing tiny's aggregates
    thread = threading.Thread(target=render, args=(experiment, store))
    thread.start()
    time.sleep(1.0)
    assert thread.is_alive() and not (store.experiment_dir("tiny") / "long.csv").exists()
    holder.release()
    thread.join(timeout=120)
    assert not thread.is_alive() and (store.experiment_dir("tiny") / "long.csv").is_file()
    assert capsys.readouterr().err.count("[pipeline] waiting for the tables and figures of tiny: locked by pid") == 1
