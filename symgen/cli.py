"""The `symgen` command."""

from __future__ import annotations

import argparse
import difflib
import logging
import os
import shutil
import sys
import textwrap
import time

from symgen._version import __version__
from symgen.errors import InputError, SymgenError
from symgen.tools.args import OneLineParser, image_size, int_range, positive_float, threads_arg

# what to try when pixels fail, by outcome (the summary line of `symgen render`)
FAILURE_HINTS = {
    "newton_failed": "try a smaller --dt",
    "non_finite": "try a smaller --dt",
    "max_steps": "the rays ran out of steps: try a larger --dt or raise the scene's max_steps",
    "cancelled": "the render was interrupted",
}


def _param(text):
    name, sep, value = text.partition("=")
    try:
        if not sep or not name.strip():
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--param must look like NAME=NUMBER (e.g. a=0.5), got {text!r}") from None


class ProgressBar:
    """A one-line progress bar on stderr, redrawn at most ten times a second.

    The time left is estimated from the rays traced since the first call (tracing
    starts then: code generation and compilation come before it and are not
    counted), and only once 2% of the rays are done: the first rays finish out of
    order with the expensive ones still running."""

    def __init__(self, stream=sys.stderr, width=40):
        self.stream, self.width, self.last = stream, width, 0.0
        self.t0 = self.done0 = None

    def eta(self, done, total, now):
        """Seconds left, or None while there is too little to go on."""
        if self.t0 is None or done - self.done0 < 0.02 * total or now <= self.t0:
            return None
        rate = (done - self.done0) / (now - self.t0)
        return (total - done) / rate

    def __call__(self, done, total):
        now = time.perf_counter()
        if self.t0 is None:
            self.t0, self.done0 = now, done
        if now - self.last < 0.1 and done < total:
            return
        self.last = now
        frac = done / total if total else 1.0
        bar = "#" * int(frac * self.width)
        eta = self.eta(done, total, now)
        left = f"eta {eta:5.1f} s" if eta is not None else "eta     ? s"
        self.stream.write(f"\r[{bar:<{self.width}}] {100 * frac:5.1f}%  {done}/{total} rays  {left} ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def _is_path(name):
    """A scene argument that names a file rather than a built-in scene."""
    return name.endswith(".toml") or "/" in name or os.sep in name or os.path.exists(name)


def load_scene_arg(name, sky=None, disk=False, allow_outside=False):
    """The scene `symgen render NAME` means: a built-in scene, or a .toml scene file
    (whose paths stay in its folder unless allow_outside)."""
    from symgen.tracing import scenes as scn

    if name in scn.BUILTIN:
        kw = {"sky": sky} if sky else {}
        if disk:
            if name != "kerr":
                raise InputError(f"--disk is an option of the kerr scene, not of {name}")
            kw["disk"] = True
        return scn.BUILTIN[name](**kw)
    if _is_path(name):
        from symgen.tracing.scenefile import load_scene

        scene = load_scene(name, allow_outside=allow_outside)
        if sky:  # the file's own sky is replaced, as for the built-in scenes
            import dataclasses

            scene = dataclasses.replace(scene, sky=sky)
        return scene
    close = difflib.get_close_matches(name, list(scn.BUILTIN), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise InputError(
        f"unknown scene {name!r}{hint}: the built-in scenes are {', '.join(scn.BUILTIN)} "
        "(symgen scenes describes them); a scene file is a path ending in .toml"
    )


def failure_summary(counts, total):
    """One line about the pixels that failed, or None if none did."""
    failed = {k: v for k, v in counts.items() if k in FAILURE_HINTS and v}
    if not failed:
        return None
    (worst, n), *others = sorted(failed.items(), key=lambda kv: -kv[1])
    more = "".join(f", {v} {k}" for k, v in others)
    return f"{n} of {total} pixels {worst}{more}; {FAILURE_HINTS[worst]}"


def _save_to_stdout(img):
    """'-o -': the PNG written through to standard output, whatever it is (a pipe, a
    file, /dev/null); produced in a private temporary directory first."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="symgen-out-") as d:
        path = img.save(os.path.join(d, "render.png"))
        with open(path, "rb") as fh:
            shutil.copyfileobj(fh, sys.stdout.buffer)
    sys.stdout.buffer.flush()


def cmd_render(args):
    from symgen.render.render import render
    from symgen.tracing.camera import Camera

    scene = load_scene_arg(args.scene, args.sky, args.disk, args.allow_outside_paths)
    if args.param:
        scene = scene.with_params(**dict(args.param))
    if args.size:
        c = scene.camera
        scene = scene.with_camera(Camera(c.position, c.look_at, c.up, c.fov_deg, *args.size))
    bar = None if args.quiet or not sys.stderr.isatty() else ProgressBar()
    from symgen.render.distributed import client_for  # imports dask only with --scheduler

    with client_for(args.scheduler, timeout=args.scheduler_timeout) as client:
        img = render(
            scene,
            scheme=args.scheme,
            mode=args.mode,
            supersample=args.supersample,
            threads=args.threads,
            progress=bar,
            client=client,
            dt=args.dt,
            newton_tol=args.newton_tol,
        )
    # '-o -': the PNG on standard output (a pipe or a file: written through, not replaced)
    if args.output == "-":
        _save_to_stdout(img)
    else:
        img.save(args.output)
    out = sys.stderr if args.output == "-" else sys.stdout  # the summary must not corrupt the PNG
    print(
        f"{args.output}: {scene.name} {img.width}x{img.height}, scheme {img.meta['scheme']} ({args.mode}), "
        f"{img.meta['seconds']:.2f} s; " + ", ".join(f"{k} {v}" for k, v in sorted(img.counts().items())),
        file=out,
    )
    for path, save, what in ((args.fits, img.save_fits, "FITS"), (args.npz, img.save_npz, "numpy")):
        if path:
            save(path)
            names = ", ".join(list(img.maps) + ["status", "evaluations", "energy_error", "exit"])
            print(f"{path}: per-pixel maps ({names}) and provenance, {what}")
    if args.error_map:
        img.save_error_map(args.error_map)
        print(f"{args.error_map}: energy error map", file=out)
    if args.cost_map:
        img.save_cost_map(args.cost_map)
        print(f"{args.cost_map}: cost map (Hamiltonian evaluations per pixel)", file=out)
    summary = failure_summary(img.counts(), img.width * img.height)
    if summary:
        print(f"symgen: {summary}", file=sys.stderr)
        return 1
    return 0


def cmd_scenes(args):
    from symgen.tracing import scenes as scn

    width = max(60, shutil.get_terminal_size((100, 24)).columns - 1)
    for name, text in scn.describe():
        print(textwrap.fill(text, width, initial_indent=f"{name:14s} ", subsequent_indent=" " * 15))


def cmd_generate(args):
    from symgen.tools import examples

    for path in examples.write_generated(args.directory, modes=tuple(args.modes)):
        print(path)


def cmd_figures(args):
    from symgen.tools import figures

    for path in figures.make_all(args.out, size=args.size):
        print(path)


def cmd_cache(args):
    from symgen.build import cache as build

    if args.action == "info":
        info = build.cache_info()
        print(f"{info['path']}: {info['entries']} kernels, {info['bytes'] / 1e6:.1f} MB")
    else:
        print(f"removed {build.cache_clear()} kernels")


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever sys.stderr is when a message comes (not the stream of the
    first call: main() may run again with stderr replaced, as in tests)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def _stderr_messages():
    logger = logging.getLogger("symgen")
    if not any(getattr(h, "_symgen_cli", False) for h in logger.handlers):
        h = _StderrHandler()
        h.setFormatter(logging.Formatter("%(message)s"))
        h._symgen_cli = True
        logger.addHandler(h)
    logger.setLevel(logging.INFO)


def main(argv=None):
    """The symgen command; returns its exit code (130 after Ctrl-C, at any moment)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("\nsymgen: interrupted", file=sys.stderr)
        return 130


def _main(argv):
    ap = OneLineParser(prog="symgen", description=__doc__)
    ap.add_argument("--version", action="version", version=f"symgen {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="render a built-in scene or a scene file (.toml)")
    r.add_argument("scene", help="a built-in scene (symgen scenes lists them) or the path of a .toml scene file")
    r.add_argument("--size", type=image_size, help="WIDTHxHEIGHT (default: the scene's camera)")
    r.add_argument("--scheme", default=None, help="integrator (default: the scene's own)")
    r.add_argument("--mode", default="symbolic", choices=["symbolic", "autodiff"])
    r.add_argument("--supersample", type=int_range(1, 8), default=1)
    r.add_argument("--threads", type=threads_arg)
    r.add_argument("--dt", type=positive_float, help="the integrator's step (default: the scene's, for its scheme)")
    r.add_argument("--newton-tol", type=positive_float, help="tolerance of the implicit solve (default: the scene's)")
    r.add_argument("--sky", help="equirectangular sky image (default: procedural, or the scene file's)")
    r.add_argument(
        "--disk",
        action="store_true",
        help="kerr: add a thin Novikov-Thorne disk from the ISCO to 20M (maps: --fits/--npz)",
    )
    r.add_argument(
        "--param",
        type=_param,
        action="append",
        metavar="NAME=VALUE",
        help="set a runtime parameter of the scene (repeatable), e.g. --param a=0.5 for kerr",
    )
    r.add_argument(
        "-o", "--output", default="render.png", help="the PNG (default render.png); '-' writes it to standard output"
    )
    r.add_argument(
        "--allow-outside-paths",
        action="store_true",
        help="let a scene file name files outside its own folder (a sky image)",
    )
    r.add_argument(
        "--fits", help="also write every per-pixel map with provenance as FITS here (pip install 'symgen[fits]')"
    )
    r.add_argument("--npz", help="also write every per-pixel map with provenance as numpy .npz here")
    r.add_argument("--error-map", help="also write the energy error map (paper Fig. 6) here")
    r.add_argument("--cost-map", help="also write the evaluations-per-pixel map here")
    r.add_argument("-q", "--quiet", action="store_true")
    r.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="render the tiles on a Dask cluster: tcp://HOST:8786, a scheduler file "
        "(.json), or local[:N] for N worker processes here (pip install 'symgen[dask]')",
    )
    r.add_argument(
        "--scheduler-timeout",
        type=positive_float,
        default=10.0,
        metavar="SECONDS",
        help="give up connecting to the scheduler after this long (default 10)",
    )
    r.set_defaults(func=cmd_render)

    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=cmd_scenes)

    g = sub.add_parser("generate", help="write the generated C of the built-in models")
    g.add_argument("directory", nargs="?", default="generated")
    g.add_argument("--modes", nargs="+", default=["symbolic", "autodiff"], choices=["symbolic", "autodiff"])
    g.set_defaults(func=cmd_generate)

    f = sub.add_parser("figures", help="render the documentation's pictures (paper Fig. 2, 3, 4, 6)")
    f.add_argument("--out", default="docs")
    f.add_argument("--size", type=int_range(16, 4096), default=400)
    f.set_defaults(func=cmd_figures)

    c = sub.add_parser("cache", help="the compiled-kernel cache")
    c.add_argument("action", choices=["info", "clear"])
    c.set_defaults(func=cmd_cache)

    # bench and cost take their choices from the model and scheme tables (sympy): their
    # parsers are built unless the command is one that a process from the cache runs
    words = sys.argv[1:] if argv is None else [str(a) for a in argv]
    if next((w for w in words if not w.startswith("-")), None) not in ("render", "scenes", "cache"):
        from symgen.tools.bench import add_bench_parser
        from symgen.tools.cost import add_cost_parser

        add_cost_parser(sub)
        add_bench_parser(sub)

    args = ap.parse_args(argv)
    if not getattr(args, "quiet", False):  # code generation and compilation take seconds: say so
        _stderr_messages()
    try:
        code = args.func(args)
    except (SymgenError, OSError) as e:  # user errors: one line, no traceback
        print(f"symgen: error: {_one_line(e)}", file=sys.stderr)
        return 2
    return code or 0


def _one_line(e: BaseException) -> str:
    if not isinstance(e, OSError):
        return str(e)
    text = f"{e.filename}: {e.strerror or e}" if e.filename else str(e)
    return " ".join(text.split())


if __name__ == "__main__":
    sys.exit(main())
