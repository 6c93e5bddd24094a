import errno

import pytest

from tia.cli import run_command
from tia.config import ConfigError
from tia.rundir import RunDirError


def test_help_prints_the_doc_and_does_no_work(capsys):
    def body(args):
        raise AssertionError("no work on --help")
    assert run_command(["x=1", "--help"], "the doc", "tia.thing", body) == 0
    assert capsys.readouterr().out == "the doc\n"


def test_the_body_gets_the_overrides_and_its_status_is_the_commands():
    seen = []
    assert run_command(["a=1"], "", "tia.thing", lambda args: seen.append(args) or 3) == 3
    assert seen == [["a=1"]]


def test_cfg_job_shows_the_config_instead_of_the_work():
    shown = []

    def body(args):
        raise AssertionError("no work on --cfg job")
    assert run_command(["a=1", "--cfg", "job"], "", "tia.thing", body, show_config=lambda a: shown.append(a) or 0) == 0
    assert shown == [["a=1"]]


def test_a_command_without_a_config_to_show_refuses_cfg_job(capsys):
    def body(args):
        raise AssertionError("no work on a refused flag")
    assert run_command(["run_dir=runs/a", "--cfg", "job"], "", "tia.thing", body) == 2
    assert "unknown flag '--cfg'; python -m tia.thing takes key=value options and --help" in capsys.readouterr().err


@pytest.mark.parametrize("error, line", [
    (ConfigError("unknown key 'x'"), "error: unknown key 'x'"),
    (RunDirError("runs/a/config.yaml is damaged"), "error: runs/a/config.yaml is damaged"),
    (OSError(errno.ENOSPC, "No space left on device", "runs/a/metrics.jsonl"),
     "error: runs/a/metrics.jsonl: No space left on device. Nothing finished was lost"),
    (FileNotFoundError("runs/a/checkpoints holds no checkpoint"), "error: runs/a/checkpoints holds no checkpoint"),
])
def test_bad_input_and_failed_writes_are_one_error_line_and_status_2(error, line, capsys):
    def body(args):
        raise error
    assert run_command([], "", "tia.thing", body) == 2
    assert capsys.readouterr().err.startswith(line)


def test_hydra_habits_are_refused_in_the_commands_name(capsys):
    assert run_command(["-m", "seed=0,1"], "", "tia.thing", lambda args: 0) == 2
    assert "python -m tia.thing has no '-m'" in capsys.readouterr().err
