"""Resources are checked before the work starts (threads, the memory of a render, of
saved trajectories and of a decoded sky image, autodiff duals of any dimension),
and time is bounded (network operations time out with a clear error; a progress
callback that fails cancels the kernel like Ctrl-C). Crashes are provoked in
child processes, so that a regression fails a test instead of killing the run."""

import os
import socket
import threading
import time

import numpy as np
import pytest
import sympy as sp
from helpers import child_env, memory_limit, one_line_error, run_cli, run_python

import symgen
from symgen import InputError

_LIMIT = memory_limit(6)


def _python(code, timeout=300, **env):
    return run_python("-c", code, env=child_env(**env), timeout=timeout, preexec_fn=_LIMIT)


def _cli(*args, timeout=120, **env):
    return run_cli(*args, env=child_env(**env), timeout=timeout, preexec_fn=_LIMIT)


OSCILLATOR = """
import sympy as sp, symgen, numpy as np
q, p = sp.symbols("q p")
k = symgen.compile(symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p]), scheme="gl4")
"""


# --- threads -------------------------------------------------------------------------------
def test_a_huge_thread_count_is_refused_not_an_openmp_abort():
    out = _python(
        OSCILLATOR
        + """
try:
    k.integrate(np.zeros((4, 1)), np.ones((4, 1)), dt=0.1, steps=10, threads=10**6)
    print("ran")
except symgen.InputError as e:
    print("InputError", e)
"""
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("InputError threads must be an integer from 1 to"), out.stdout
    assert "got 1000000" in out.stdout


def test_omp_num_threads_huge_is_refused():
    out = _python(
        OSCILLATOR
        + """
try:
    k.integrate(np.zeros((4, 1)), np.ones((4, 1)), dt=0.1, steps=10)
    print("ran")
except symgen.InputError as e:
    print("InputError", e)
""",
        OMP_NUM_THREADS="1000000",
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("InputError OMP_NUM_THREADS must be an integer from 1 to"), out.stdout


def test_cli_huge_threads_is_one_line():
    one_line_error(
        _cli("render", "schwarzschild", "--size", "4x4", "--threads", "1000000"),
        "--threads",
        "1000000",
        "an integer from 1 to",
    )


# --- memory --------------------------------------------------------------------------------
def test_saved_trajectories_beyond_memory_are_refused_before_allocating():
    out = _python(
        OSCILLATOR
        + """
import time
t = time.perf_counter()
try:
    k.integrate(np.zeros((2, 1)), np.ones((2, 1)), dt=0.1, steps=10**9, save_every=1)
    print("ran")
except symgen.InputError as e:
    print("InputError", round(time.perf_counter() - t, 2), e)
""",
        timeout=120,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.startswith("InputError"), out.stdout
    secs = float(out.stdout.split()[1])
    assert secs < 1.0 and "GiB" in out.stdout and "save_every" in out.stdout, out.stdout


def test_saved_trajectories_are_checked_against_symgen_max_memory(get_kernel):
    k = get_kernel("harmonic", "gl4")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SYMGEN_MAX_MEMORY", "50M")
        with pytest.raises(
            InputError,
            match=r"save fewer states",
        ):
            k.integrate(np.zeros((4, 1)), np.ones((4, 1)), dt=0.1, steps=10**6, save_every=1)
        r = k.integrate(np.zeros((4, 1)), np.ones((4, 1)), dt=0.1, steps=10**6, save_every=1000)
    assert r.q_traj.shape == (4, 1001, 1)


def _bh(size):
    cam = symgen.Camera(position=(-30, 0, 0), look_at=(0, 0, 0), up=(0, 0, 1), fov_deg=30, width=size, height=size)
    return symgen.scenes.schwarzschild(camera=cam)


def test_a_render_beyond_memory_is_refused_before_tracing(monkeypatch):
    monkeypatch.setenv("SYMGEN_MAX_MEMORY", "100M")
    t = time.perf_counter()
    with pytest.raises(InputError, match=r"rendering 1024x1024 pixels.* needs about \d+ MB .*smaller image"):
        symgen.render(_bh(1024))
    assert time.perf_counter() - t < 1.0
    out = _cli("render", "schwarzschild", "--size", "1024x1024", "-o", os.devnull + ".png", SYMGEN_MAX_MEMORY="100M")
    one_line_error(out, "1024x1024", "MB", "SYMGEN_MAX_MEMORY")


def test_the_largest_image_the_cli_accepts_is_refused_up_front():
    t = time.perf_counter()
    out = _cli("render", "schwarzschild", "--size", "16384x16384", timeout=60)
    one_line_error(out, "16384x16384", "GB")
    assert time.perf_counter() - t < 30


def test_a_small_file_that_decodes_to_a_huge_sky_is_refused(tmp_path, monkeypatch):
    from PIL import Image

    f = tmp_path / "big.png"
    Image.new("RGB", (4096, 2048)).save(f)
    assert f.stat().st_size < 200_000  # small compressed, 8.4 Mpixel decoded
    monkeypatch.setenv("SYMGEN_MAX_MEMORY", "300M")
    with pytest.raises(InputError, match=r"decoding the sky image .*4096x2048.* needs about 1.\d+ GB.*smaller image"):
        symgen.scenes.schwarzschild(sky=str(f))
    out = _cli("render", "schwarzschild", "--size", "4x4", "--sky", f, SYMGEN_MAX_MEMORY="300M")
    one_line_error(out, "4096x2048", "smaller image")


# --- autodiff duals of any dimension --------------------------------------------------------
def test_a_50_dof_quadratic_hamiltonian_in_autodiff_mode_does_not_crash():
    """Its second-order duals (5151 doubles each) used to live on the C stack and
    crashed the process; now they live in a per-thread arena. The Hessian of a
    quadratic H is its constant matrix, exactly."""
    out = _python(
        """
import sympy as sp, symgen, numpy as np
d = 50
q = sp.symbols(f"q0:{d}"); p = sp.symbols(f"p0:{d}")
H = sum(p[i]**2 / 2 + (i + 1) * q[i]**2 / 2 for i in range(d)) + sum(q[i] * q[i + 1] / 8 for i in range(d - 1))
k = symgen.compile(symgen.Hamiltonian(H, list(q), list(p)), scheme="gl4", mode="autodiff")
A = np.diag(np.arange(1.0, d + 1)) + (np.eye(d, k=1) + np.eye(d, k=-1)) / 8
rng = np.random.default_rng(1)
q0, p0 = rng.normal(size=(3, d)), rng.normal(size=(3, d))
dq, dp, hqq, hqp, hpp = k.derivatives(q0, p0)
r = k.integrate(q0, p0, dt=0.01, steps=20, threads=2)
drift = np.abs(k.energy(r.q, r.p) - k.energy(q0, p0)).max()
print("ran", list(r.status), float(np.abs(hqq - A).max()), float(np.abs(hqp).max()),
      float(np.abs(hpp - np.eye(d)).max()), float(np.abs(dq - q0 @ A).max()), float(drift))
""",
        timeout=900,
    )
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    words = out.stdout.split()
    assert words[0] == "ran" and out.stdout.count("'ok'") == 3, out.stdout
    hqq, hqp, hpp, grad, drift = map(float, words[-5:])
    assert hqq == 0 and hqp == 0 and hpp == 0 and grad < 1e-13 and drift < 1e-8, out.stdout


# --- bounded time ----------------------------------------------------------------------------
def test_a_failing_progress_callback_cancels_the_kernel():
    q, p = sp.symbols("q p")
    k = symgen.compile(symgen.Hamiltonian(p**2 / 2 + q**2 / 2, [q], [p]), scheme="gl4", events=[100 - q])
    args = (np.zeros((2, 1)), np.full((2, 1), 0.5))

    def progress(done, total):
        raise RuntimeError("the progress display broke")

    t = time.perf_counter()
    with pytest.raises(RuntimeError, match="the progress display broke"):
        k.trace(*args, dt=0.1, max_steps=25_000_000, threads=1, solver="fixed_point", progress=progress)
    assert time.perf_counter() - t < 5.0
    cpu = time.process_time()
    time.sleep(1.0)
    assert time.process_time() - cpu < 0.3, "the kernel is still running"
    t = time.perf_counter()
    r = k.trace(*args, dt=0.1, max_steps=10, threads=1, solver="fixed_point")  # the same helper thread
    assert time.perf_counter() - t < 2.0 and list(r.status) == ["max_steps", "max_steps"]


def _needs_dask():
    import distributed  # noqa: F401  (the test extra installs dask: a missing one fails)


@pytest.fixture
def silent_server():
    """A TCP server that accepts connections and never says anything."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(16)
    conns, stop = [], threading.Event()

    def accept():
        s.settimeout(0.2)
        while not stop.is_set():
            try:
                conns.append(s.accept()[0])
            except OSError:
                pass

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield f"tcp://127.0.0.1:{s.getsockname()[1]}"
    stop.set()
    t.join(2)
    for c in conns:
        c.close()
    s.close()


def test_a_scheduler_that_never_answers_times_out(silent_server):
    _needs_dask()
    from symgen.render.distributed import connect

    t = time.perf_counter()
    with pytest.raises(InputError, match=r"no answer within 1 s"):
        connect(silent_server, timeout=1.0)
    assert time.perf_counter() - t < 10
    t = time.perf_counter()
    out = _cli(
        "render", "schwarzschild", "--size", "4x4", "--scheduler", silent_server, "--scheduler-timeout", "2", timeout=90
    )
    one_line_error(out, silent_server, "no answer within 2 s")
    assert time.perf_counter() - t < 60


def test_a_missing_scheduler_file_is_one_line(tmp_path):
    _needs_dask()
    missing = tmp_path / "scheduler.json"
    out = _cli("render", "schwarzschild", "--size", "4x4", "--scheduler", missing, timeout=90)
    one_line_error(out, "cannot read Dask scheduler file", missing)


def test_local_zero_workers_is_refused():
    _needs_dask()
    out = _cli("render", "schwarzschild", "--size", "4x4", "--scheduler", "local:0", timeout=90)
    one_line_error(out, "local:N needs an integer N from 1 to", "local:0")
