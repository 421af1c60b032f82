"""The ``strandrisk`` command: ``reproduce``, ``data build``, ``benchmark``, ``env``."""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

from .fields.paths import FIGURES_DIR, ROOT


def _reproduce(args) -> int:
    from .repro.pipeline import PipelineError, run_pipeline

    try:
        manifest = run_pipeline(args.preset, figures_dir=Path(args.figures_dir),
                                only=args.only or None, progress=not args.quiet)
    except (ValueError, PipelineError) as err:
        print(f"strandrisk reproduce: {err}", file=sys.stderr)
        return 1
    print(f"figures and tables in {manifest.parent} (list: {manifest})")
    return 0


def _data_build(args) -> int:
    script = ROOT / "data" / "build.py"
    module = runpy.run_path(str(script))
    return int(module["main"](args.rest) or 0)


def _split_data_build(argv):
    """``data build`` forwards every later argument (options included) to data/build.py."""
    if len(argv) >= 2 and argv[0] == "data" and argv[1] == "build":
        return argv[:2], argv[2:]
    return argv, None


def _benchmark(args) -> int:
    """``strandrisk benchmark``: missions + closed-loop runs of a preset, resumable."""
    from .repro.preset_keys import known_controller
    from .repro.presets import load_preset

    try:
        values = load_preset(args.preset)  # every key checked before JAX is even imported
        bad = [c for c in args.controllers or () if not known_controller(c)]
        if bad:
            raise ValueError(f"--controllers: names no controller: {bad[0]!r}")
        from .repro.scenario import from_preset

        df = from_preset(args.preset, values).run_benchmark(
            args.results, controllers=args.controllers, scheduler=args.scheduler,
            workers=args.workers, hazard_half_width_km=args.hazard_half_width_km,
            perfect_forecast=args.perfect_forecast)
        print(f"{len(df)} records in {args.results}")
        return 0
    except ValueError as err:  # bad input: one line, no traceback
        print(f"strandrisk benchmark: {err}", file=sys.stderr)
        return 1


def _env(args) -> int:
    from .repro.pipeline import environment_report

    print(environment_report())
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``strandrisk`` command."""
    p = argparse.ArgumentParser(prog="strandrisk", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("reproduce", help="run every numbered notebook with a preset")
    r.add_argument("--preset", default="default", help="smoke, default, paper or a YAML path")
    r.add_argument("--figures-dir", default=str(FIGURES_DIR), help="output folder")
    r.add_argument("--only", nargs="*", help="notebook name prefixes to run, e.g. 02 05")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=_reproduce)

    d = sub.add_parser("data", help="embedded data")
    dsub = d.add_subparsers(dest="data_command", required=True)
    b = dsub.add_parser("build", help="rebuild the embedded real-data extracts in data/")
    b.set_defaults(rest=[])
    b.set_defaults(func=_data_build)

    m = sub.add_parser("benchmark", help="run the closed-loop controller benchmark")
    m.add_argument("--preset", default="default", help="smoke, default, paper or a YAML path")
    m.add_argument("--results", required=True, help="results store (a folder); resumes")
    m.add_argument("--scheduler", default=None,
                   help="Dask scheduler address; default: a LocalCluster on 127.0.0.1; "
                        "'serial' runs in this process")
    m.add_argument("--workers", type=int, default=None, help="LocalCluster workers")
    m.add_argument("--controllers", nargs="*", default=None, help="subset of controllers")
    m.add_argument("--hazard-half-width-km", type=float, default=None,
                   help="record hours/km in the shipping lanes (REAL, this half width) and the "
                        "garbage patch (APPROXIMATE); lets Hazard-MTR-w<w> fly")
    m.add_argument("--perfect-forecast", action="store_true",
                   help="plan on the truth (the paper's known currents): what strands "
                        "then is the solver's or the controller's, not the forecast's")
    m.set_defaults(func=_benchmark)

    e = sub.add_parser("env", help="print the environment record")
    e.set_defaults(func=_env)
    return p


def main(argv=None) -> int:
    """Entry point of the ``strandrisk`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    argv, forwarded = _split_data_build(argv)
    args = build_parser().parse_args(argv)
    if forwarded is not None:
        args.rest = forwarded
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
