"""The `symgen` command."""

from __future__ import annotations

import argparse
import sys
import time

from symgen.errors import SymgenError


def _size(text):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 400x300, got {text!r}") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError("size must be positive")
    return w, h


class ProgressBar:
    """A one-line progress bar on stderr, redrawn at most ten times a second."""

    def __init__(self, stream=sys.stderr, width=40):
        self.stream, self.width, self.t0, self.last = stream, width, time.perf_counter(), 0.0

    def __call__(self, done, total):
        now = time.perf_counter()
        if now - self.last < 0.1 and done < total:
            return
        self.last = now
        frac = done / total if total else 1.0
        bar = "#" * int(frac * self.width)
        eta = (now - self.t0) * (1 - frac) / frac if frac > 0 else float("nan")
        self.stream.write(f"\r[{bar:<{self.width}}] {100 * frac:5.1f}%  {done}/{total} rays  eta {eta:5.1f} s ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


def cmd_render(args):
    from symgen.render.render import render
    from symgen.tracing import scenes as scn
    from symgen.tracing.camera import Camera

    if args.scene in scn.BUILTIN:
        scene = scn.BUILTIN[args.scene](**({"sky": args.sky} if args.sky else {}))
    else:
        from symgen.tracing.scenefile import load_scene

        scene = load_scene(args.scene)
    if args.size:
        c = scene.camera
        scene = scene.with_camera(Camera(c.position, c.look_at, c.up, c.fov_deg, *args.size))
    bar = None if args.quiet or not sys.stderr.isatty() else ProgressBar()
    from symgen.render.distributed import client_for  # imports dask only with --scheduler

    with client_for(args.scheduler) as client:
        img = render(
            scene,
            scheme=args.scheme,
            mode=args.mode,
            supersample=args.supersample,
            threads=args.threads,
            progress=bar,
            client=client,
        )
    img.save(args.output)
    print(
        f"{args.output}: {scene.name} {img.width}x{img.height}, scheme {img.meta['scheme']} ({args.mode}), "
        f"{img.meta['seconds']:.2f} s; " + ", ".join(f"{k} {v}" for k, v in sorted(img.counts().items()))
    )
    if args.error_map:
        img.save_error_map(args.error_map)
        print(f"{args.error_map}: energy error map")
    if args.cost_map:
        img.save_cost_map(args.cost_map)
        print(f"{args.cost_map}: cost map (Hamiltonian evaluations per pixel)")


def cmd_scenes(args):
    from symgen.tracing import scenes as scn

    for name, text in scn.describe():
        print(f"{name:14s} {text}")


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


def main(argv=None):
    """The symgen command; returns its exit code (130 after Ctrl-C, at any moment)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("\nsymgen: interrupted", file=sys.stderr)
        return 130


def _main(argv):
    ap = argparse.ArgumentParser(prog="symgen", description=__doc__)
    sub = ap.add_subparsers(dest="command", required=True)

    r = sub.add_parser("render", help="render a built-in scene or a scene file (.toml)")
    r.add_argument("scene", help="schwarzschild, mirage, fisheye, or a path to a .toml scene")
    r.add_argument("--size", type=_size, help="WIDTHxHEIGHT (default: the scene's camera)")
    r.add_argument("--scheme", default=None, help="integrator (default: the scene's own)")
    r.add_argument("--mode", default="symbolic", choices=["symbolic", "autodiff"])
    r.add_argument("--supersample", type=int, default=1)
    r.add_argument("--threads", type=int)
    r.add_argument("--sky", help="equirectangular sky image (default: procedural)")
    r.add_argument("-o", "--output", default="render.png")
    r.add_argument("--error-map", help="also write the energy error map (paper Fig. 6) here")
    r.add_argument("--cost-map", help="also write the evaluations-per-pixel map here")
    r.add_argument("-q", "--quiet", action="store_true")
    r.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="render the tiles on a Dask cluster: tcp://HOST:8786, a scheduler file "
        "(.json), or local[:N] for N worker processes here (pip install 'symgen[dask]')",
    )
    r.set_defaults(func=cmd_render)

    s = sub.add_parser("scenes", help="list the built-in scenes")
    s.set_defaults(func=cmd_scenes)

    g = sub.add_parser("generate", help="write the generated C of the built-in models")
    g.add_argument("directory", nargs="?", default="generated")
    g.add_argument("--modes", nargs="+", default=["symbolic", "autodiff"])
    g.set_defaults(func=cmd_generate)

    f = sub.add_parser("figures", help="render the README's pictures (paper Fig. 2, 3, 4, 6)")
    f.add_argument("--out", default="docs")
    f.add_argument("--size", type=int, default=400)
    f.set_defaults(func=cmd_figures)

    c = sub.add_parser("cache", help="the compiled-kernel cache")
    c.add_argument("action", choices=["info", "clear"])
    c.set_defaults(func=cmd_cache)

    from symgen.tools.bench import add_bench_parser
    from symgen.tools.cost import add_cost_parser

    add_cost_parser(sub)
    add_bench_parser(sub)

    args = ap.parse_args(argv)
    try:
        code = args.func(args)
    except SymgenError as e:
        print(f"symgen: error: {e}", file=sys.stderr)
        return 2
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
