"""Every malformed command-line argument gets exit code 2 and one line on stderr
naming the argument, the value and what is allowed; never a traceback. A table of
bad values for every option of every subcommand, run in-process (symgen.cli.main)."""

import pytest

from symgen.cli import main

# (argv, words the one line must contain: the argument, then the value)
BAD = [
    # render
    (["render", "schwarzschild", "--size", "abc"], ["--size", "'abc'", "WIDTHxHEIGHT"]),
    (["render", "schwarzschild", "--size", "0x10"], ["--size", "'0x10'", "from 1 to 16384"]),
    (["render", "schwarzschild", "--size", "10x0"], ["--size", "'10x0'"]),
    (["render", "schwarzschild", "--size=-5x5"], ["--size", "'-5x5'"]),
    (["render", "schwarzschild", "--size", "99999x10"], ["--size", "'99999x10'", "16384"]),
    (["render", "schwarzschild", "--size", "10x10x10"], ["--size", "'10x10x10'"]),
    (["render", "schwarzschild", "--size", ""], ["--size", "''"]),
    (["render", "schwarzschild", "--supersample", "0"], ["--supersample", "'0'", "from 1 to 8"]),
    (["render", "schwarzschild", "--supersample", "9"], ["--supersample", "'9'", "from 1 to 8"]),
    (["render", "schwarzschild", "--supersample", "1.5"], ["--supersample", "'1.5'"]),
    (["render", "schwarzschild", "--supersample", "x"], ["--supersample", "'x'"]),
    (["render", "schwarzschild", "--threads", "0"], ["--threads", "'0'", "an integer from 1 to"]),
    (["render", "schwarzschild", "--threads", "-1"], ["--threads", "'-1'"]),
    (["render", "schwarzschild", "--threads", "1000000"], ["--threads", "'1000000'"]),
    (["render", "schwarzschild", "--threads", "two"], ["--threads", "'two'"]),
    (["render", "schwarzschild", "--mode", "fast"], ["--mode", "'fast'", "symbolic"]),
    (["render", "schwarzschild", "--scheme", "gl5", "--size", "2x2"], ["scheme", "'gl5'", "available"]),
    (["render", "schwarzschild", "--scheduler-timeout", "0"], ["--scheduler-timeout", "'0'", "> 0"]),
    (["render", "schwarzschild", "--scheduler-timeout", "-3"], ["--scheduler-timeout", "'-3'"]),
    (["render", "schwarzschild", "--scheduler-timeout", "nan"], ["--scheduler-timeout", "'nan'", "finite"]),
    (["render", "schwarzschild", "--scheduler-timeout", "inf"], ["--scheduler-timeout", "'inf'", "finite"]),
    (["render", "schwarzschild", "--scheduler-timeout", "soon"], ["--scheduler-timeout", "'soon'", "number"]),
    (["render", "no-such-scene.toml"], ["scene file", "no-such-scene.toml", "does not exist"]),
    (["render", "schwarzschild", "--sky", "/nonexistent/sky.png"], ["sky image", "/nonexistent/sky.png"]),
    (["render", "schwarzschild", "--frobnicate"], ["unrecognized arguments", "--frobnicate"]),
    (["render"], ["scene", "required"]),
    # cost
    (["cost", "pendulum", "--dt", "0"], ["--dt", "'0'", "> 0"]),
    (["cost", "pendulum", "--dt", "-0.1"], ["--dt", "'-0.1'", "> 0"]),
    (["cost", "pendulum", "--dt", "nan"], ["--dt", "'nan'", "finite"]),
    (["cost", "pendulum", "--dt", "fast"], ["--dt", "'fast'", "number"]),
    (["cost", "pendulum", "--steps", "0"], ["--steps", "'0'", "an integer >= 1"]),
    (["cost", "pendulum", "--steps", "-5"], ["--steps", "'-5'"]),
    (["cost", "pendulum", "--steps", "1e3"], ["--steps", "'1e3'"]),
    (["cost", "pendulum", "--repeats", "0"], ["--repeats", "'0'", "from 1 to 1000"]),
    (["cost", "pendulum", "--q0", "nan"], ["--q0", "'nan'", "finite"]),
    (["cost", "pendulum", "--p0", "x"], ["--p0", "'x'", "number"]),
    (["cost", "pendulum", "--param", "w"], ["--param", "'w'", "name=value"]),
    (["cost", "pendulum", "--param", "w=x"], ["--param", "'x'"]),
    (["cost", "pendulum", "--schemes", "gl5"], ["--schemes", "'gl5'", "choose from"]),
    (["cost", "pendulum", "--modes", "fast"], ["--modes", "'fast'", "choose from"]),
    (["cost", "pendulum", "--out", "table.txt"], ["--out", "table.txt", ".csv or .json"]),
    (["cost", "no-such-target"], ["unknown target", "'no-such-target'"]),
    (["cost"], ["target", "--hamiltonian"]),
    (
        ["cost", "--hamiltonian", "p^2/2 + import", "--q", "q", "--p", "p", "--q0", "1", "--p0", "0"],
        ["cannot parse expression", "import"],
    ),
    (["cost", "--hamiltonian", "p^2/2 + w*q", "--q", "q", "--p", "p", "--q0", "1", "--p0", "0"], ["unknown name 'w'"]),
    # bench
    (["bench", "--repeats", "0"], ["--repeats", "'0'", "from 1 to 1000"]),
    (["bench", "--jobs", "0"], ["--jobs", "'0'", "from 1 to 64"]),
    (["bench", "--jobs", "1000"], ["--jobs", "'1000'", "from 1 to 64"]),
    (["bench", "--problems", "nope"], ["--problems", "'nope'", "choose from"]),
    (["bench", "--schemes", "nope"], ["--schemes", "'nope'", "choose from"]),
    # figures, generate, cache, the command itself
    (["figures", "--size", "0"], ["--size", "'0'", "from 16 to 4096"]),
    (["figures", "--size", "100000"], ["--size", "'100000'", "from 16 to 4096"]),
    (["figures", "--size", "big"], ["--size", "'big'"]),
    (["generate", "--modes", "fast"], ["--modes", "'fast'", "choose from"]),
    (["cache", "purge"], ["action", "'purge'", "choose from"]),
    (["frobnicate"], ["'frobnicate'", "choose from"]),
    ([], ["command", "required"]),
]


@pytest.mark.parametrize("argv, words", BAD, ids=[" ".join(a) or "(nothing)" for a, _ in BAD])
def test_bad_argument_is_exit_2_and_one_line(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written where the tests run
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert list(tmp_path.iterdir()) == []


def test_output_into_a_directory_is_one_line(capsys, tmp_path):
    code = main(["render", "schwarzschild", "--size", "2x2", "-q", "-o", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and str(tmp_path) in err, err
