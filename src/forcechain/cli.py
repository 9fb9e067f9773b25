"""Command line: thin layer over the library. ``forcechain --help``.

Each command parses its flags, calls one library function, prints or saves.
Errors are one line on stderr with a non-zero exit code (2: bad input,
1: a solution that is not certified, 3: anything else); ``--traceback``
shows the full trace.
"""
from __future__ import annotations

import argparse
import ast
import sys
import warnings

import numpy as np

from .version import __version__
from .errors import ForceChainError, InputError

EXIT_UNCERTIFIED = 1
EXIT_INPUT = 2
EXIT_OTHER = 3


def _stress(text, dimension: int = 2):
    """The --stress flag: S11,S22,S12 in 2-D, S11,S22,S33,S23,S13,S12 in 3-D (default: isotropic)."""
    want, names, example = (3, "S11,S22,S12", "1,1,0") if dimension == 2 else (6, "S11,S22,S33,S23,S13,S12",
                                                                               "1,1,1,0,0,0")
    if text is None:
        return [1.0, 1.0, 0.0] if dimension == 2 else [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    parts = [p for p in str(text).replace(" ", "").split(",") if p != ""]
    count = "three" if want == 3 else "six"
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"--stress {text!r} is not {count} numbers: give {names}, e.g. {example}") from None
    if len(vals) != want:
        raise InputError(f"--stress {text!r} has {len(vals)} numbers, not {count} (a {dimension}-D sample): give "
                         f"{names}, e.g. {example}")
    return vals


def _stiffness(text):
    """--stiffness KAPPA: a number (checked by assemble, which names the fix)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--stiffness {text!r} is not a number: give κ > 0, e.g. 10") from None


def _numbers(text, flag: str):
    try:
        return [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{flag} {text!r} is not numbers separated by commas") from None


def _options(pairs):
    out = {}
    for item in pairs or []:
        if "=" not in item:
            raise InputError(f"--option {item!r} is not KEY=VALUE: e.g. --option max_steps=5000")
        k, v = item.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def build_sample_from_args(args):
    """The sample named by --size/--hexagon/--fcc (a lattice: --alpha, --seed/--delta, --bc) or --packing FILE
    (--format, --cutoff, --shrink, --wall-types, --wall-distance, --box)."""
    from .lattice import fcc_block, fcc_cell, hexagon, load_delta, parse_size, periodic_cell, rectangle

    if getattr(args, "packing", None) is not None:
        return _packing_from_args(args)
    for flag in ("format", "cutoff", "wall_types", "wall_distance", "box"):
        if getattr(args, flag, None) is not None:
            raise InputError(f"--{flag.replace('_', '-')} is for --packing FILE")

    if args.delta is not None and args.seed is not None:
        raise InputError("give either --seed or --delta, not both")
    kw = {}
    if args.delta is not None:
        kw["delta"] = load_delta(args.delta)
        kw["alpha"] = args.alpha
    else:
        kw["alpha"] = 0.01 if args.alpha is None else args.alpha
        seed = 0 if args.seed is None else args.seed
        if args.spawn_key:
            try:
                key = tuple(int(w) for w in args.spawn_key.split(","))
            except ValueError:
                raise InputError(f"--spawn-key {args.spawn_key!r} is not integers separated by commas, e.g. 12,345,6") from None
            seed = np.random.SeedSequence(seed, spawn_key=key)
        kw["seed"] = seed
    if getattr(args, "fcc", None) is not None:
        parts = str(args.fcc).lower().split("x")
        try:
            nx, ny, nz = (int(v) for v in parts)
        except ValueError:
            raise InputError(f"--fcc {args.fcc!r} is not of the form NXxNYxNZ (cubic cells), e.g. 12x12x12") from None
        return fcc_cell(nx, ny, nz, **kw) if args.bc == "periodic" else fcc_block(nx, ny, nz, **kw)
    if args.hexagon is not None:
        if args.size is not None:
            raise InputError("give either --size or --hexagon, not both")
        if args.bc == "periodic":
            raise InputError("--bc periodic needs a periodic cell (--size NXxNY), not a hexagon: use --bc walls or --bc pressure")
        return hexagon(args.hexagon, **kw)
    nx, ny = parse_size(args.size or "40x40")
    return periodic_cell(nx, ny, **kw) if args.bc == "periodic" else rectangle(nx, ny, **kw)


def _packing_from_args(args):
    from .packing_io import read_packing
    for flag in ("size", "hexagon", "fcc", "delta", "seed", "alpha", "spawn_key"):
        if getattr(args, flag, None) is not None:
            raise InputError(f"--packing FILE gives the sample: drop --{flag.replace('_', '-')}")
    if args.bc == "pressure":
        raise InputError("--bc pressure needs a lattice sample (its boundary loads come from the missing lattice "
                         "neighbours): use --bc periodic or --bc walls with --packing")
    kw = {}
    if args.cutoff is not None:
        kw["cutoff"] = args.cutoff
    if args.wall_types is not None:
        kw["wall_types"] = [t for t in str(args.wall_types).split(",") if t]
    if args.wall_distance is not None:
        kw["wall_distance"] = args.wall_distance
    if args.box is not None:
        kw["box"] = _numbers(args.box, "--box")
        kw["periodic"] = args.bc == "periodic"
    pk = read_packing(args.packing, args.format, shrink=args.shrink, **kw)
    if pk.shrunk:
        print(f"forcechain: warning: every diameter shrunk by {pk.shrunk:.6g} ({pk.shrunk / pk.spacing:.3g} mean "
              "diameters) to remove the overlaps", file=sys.stderr)
    return pk


def cmd_solve(args) -> int:
    from .io import to_json, write_solution
    from .problem import assemble
    from .solvers import solve

    sample = build_sample_from_args(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        problem = assemble(sample, args.bc, _stress(args.stress, sample.dimension), stiffness=args.stiffness)
    for w in caught:
        print(f"forcechain: warning: {w.message}", file=sys.stderr)
    opts = _options(args.option)
    if args.progress is not None:
        opts.setdefault("progress", args.progress)
    sol = solve(problem, method=args.method, tol=args.tol, **opts)
    if args.out:
        write_solution(sol, args.out, extra={"command": " ".join(sys.argv)})
    note = uniqueness_warning(sol)
    if note:
        print(f"forcechain: warning: {note}", file=sys.stderr)
    if args.json:
        print(to_json(sol.summary()))
    else:
        c = sol.certificate
        print(f"{sample.label}, bc={args.bc}, stress=({', '.join(f'{v:g}' for v in problem.stress)}): {sol.method} {sol.status} in {sol.solve_seconds:.2f} s")
        what = "spheres" if problem.dimension == 3 else "discs"
        comps = "ε11, ε22, ε12" if problem.dimension == 2 else "ε11, ε22, ε33, ε23, ε13, ε12"
        print(f"  {what} {sample.n_discs}, contacts {problem.n_contacts}, active {sol.n_active} ({sol.active_fraction:.4f})")
        print(f"  strain ({comps}) = ({', '.join(f'{v:.6g}' for v in sol.strain)})")
        print(f"  stress from eq. 3      = ({', '.join(f'{v:.6g}' for v in sol.stress)})")
        if problem.elastic:
            print(f"  elastic contacts: κ = {problem.stiffness:g} (k = {problem.contact_stiffness:.6g}), mean overlap "
                  f"{sol.mean_overlap:.6g} α a, coordination {sol.coordination:.4f}")
        print(f"  certificate: {'ok' if c.ok else 'FAILED'} (worst relative residual {c.worst:.2e}, tol {c.tol:g})")
        if args.out:
            print(f"  written to {args.out}")
    if not sol.success:
        print(f"forcechain: error: solution not certified: {sol.message}", file=sys.stderr)
        return EXIT_UNCERTIFIED
    return 0


def uniqueness_warning(sol) -> str:
    """The one-line warning of a certified answer that is not unique or not exact ("" when there is none)."""
    from .solution import strain_names
    if not sol.success:
        return ""
    parts = []
    if sol.forces_unique is False:
        parts.append(f"the forces are not unique ({sol.n_self_stresses} self-stress(es) on the active set): the "
                     "forces of least norm on the optimal face are given")
    if sol.strain_unique is False:
        free = [f"{name} ∈ [{lo:.6g}, {hi:.6g}]"
                for name, (lo, hi) in zip(strain_names(sol.problem.dimension), sol.strain_range)
                if hi > lo] if sol.strain_range is not None else []
        parts.append("the strain is not unique" + (f" ({', '.join(free)})" if free else " (its range was not computed)"))
    if not sol.exact:
        parts.append("the forces are the method's own iterate, within the certificate's tolerance of the exact "
                     "ones, not an exact solve")
    if not parts:
        return ""
    return "; ".join(parts) + ' (docs/theory.md, "When the answer is not unique")'


def _path_stress(text, flag: str, dimension: int):
    try:
        return _stress(text, dimension)
    except InputError as exc:
        raise InputError(str(exc).replace("--stress", flag, 1)) from None


def cmd_path(args) -> int:
    from .io import to_json, write_load_path
    from .solvers.path import load_path

    sample = build_sample_from_args(args)
    a = _path_stress(args.start, "--from", sample.dimension)
    b = _path_stress(args.end, "--to", sample.dimension)
    opts = _options(args.option)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = load_path(sample, args.bc, a, b, method=args.method, tol=args.tol, progress=args.progress, **opts)
    for w in caught:
        print(f"forcechain: warning: {w.message}", file=sys.stderr)
    if args.out:
        write_load_path(path, args.out, extra={"command": " ".join(sys.argv)})
    if args.json:
        print(to_json(path.summary()))
    else:
        jumps = np.abs(path.strain_jumps).max(axis=1) if path.n_events else np.zeros(0)
        print(f"{sample.label}, bc={args.bc}, stress ({', '.join(f'{v:g}' for v in a)}) → "
              f"({', '.join(f'{v:g}' for v in b)}): {path.n_events} events in {path.solve_seconds:.2f} s")
        print(f"  intervals {len(path.intervals)}, active {min(iv.n_active for iv in path.intervals)}–"
              f"{max(iv.n_active for iv in path.intervals)}, pivots {path.stats.get('pivots', 0)}, "
              f"ties {sum(e.tie for e in path.events)}, degenerate pivots {sum(e.degenerate for e in path.events)}")
        if jumps.size:
            print(f"  strain jumps: median {np.median(jumps):.3g}, largest {jumps.max():.3g}")
        print(f"  strain at t = 0: ({', '.join(f'{v:.6g}' for v in path.intervals[0].strain)}); at t = 1: "
              f"({', '.join(f'{v:.6g}' for v in path.intervals[-1].strain)})")
        print(f"  certificate: {'ok' if path.certified else 'FAILED'} on every interval's midpoint")
        if args.out:
            print(f"  written to {args.out}")
    if not path.certified:
        print("forcechain: error: the path is not certified on every interval", file=sys.stderr)
        return EXIT_UNCERTIFIED
    return 0


def cmd_campaign_run(args) -> int:
    from .campaign import run_campaign_cli
    return run_campaign_cli(args)


def cmd_campaign_status(args) -> int:
    from .campaign import status_campaign_cli
    return status_campaign_cli(args)


def cmd_reproduce(args) -> int:
    """Run ``forcechain reproduce``, then print the paper's numbers beside ours and where the report is."""
    from pathlib import Path

    from .reproduce import headline_lines, reproduce
    summary = reproduce(scale=args.scale, out=args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=args.progress)
    for line in headline_lines(summary):
        print(line)
    print(f"report: {Path(args.out) / 'report.html'}")
    return 0


def cmd_study(args) -> int:
    """Run ``forcechain study NAME``: its ensembles (resumable), its analysis and its report."""
    from pathlib import Path

    from .studies import run_study
    out = args.out or f"study_{args.name}"
    run_study(args.name, scale=args.scale, out=out, workers=args.workers, scheduler=args.scheduler,
              progress=args.progress)
    print(f"report: {Path(out) / 'report.md'}; numbers: {Path(out) / 'study.json'}")
    return 0


def cmd_export(args) -> int:
    from .export import export_vtk
    path = export_vtk(args.file, args.vtk)
    print(f"written {path}")
    return 0


def cmd_plot(args) -> int:
    from .plotting import plot_file
    path = plot_file(args.file, args.output, kind=args.kind)
    print(f"written {path}")
    return 0


def cmd_response(args) -> int:
    from .greens.ensemble import ResponseSpec, run_response
    from .lattice import parse_size

    if args.hexagon is not None and args.size is not None:
        raise InputError("give either --size or --hexagon, not both")
    disc = args.disc
    if disc != "top":
        try:
            disc = int(disc)
        except ValueError:
            raise InputError(f"--disc {args.disc!r} is not an index or 'top'") from None
    force = _numbers(args.force, "--force")
    spec = ResponseSpec(bc=args.bc, hexagon=None if args.size else (args.hexagon or 40),
                        size=tuple(parse_size(args.size)) if args.size else None, seed=args.seed, alpha=args.alpha,
                        stress=tuple(_stress(args.stress)), disc=disc, force=tuple(force), samples=args.samples,
                        scale=args.scale, method=args.method, depths=tuple(int(v) for v in _numbers(args.depths, "--depths"))
                        if args.depths else ())
    summary = run_response(spec, args.out, progress=args.progress)
    print(f"forcechain: {summary['samples']} responses ({summary['modes']['linear']} linear, "
          f"{summary['modes']['finite']} finite) in {summary['seconds']:.1f} s; report: {args.out}/report.md")
    return 0


def _add_lattice_sample_arguments(p):
    """--bc and the lattice sample of ``solve`` and ``path`` (read by :func:`build_sample_from_args`); the group
    of --size, --hexagon and --fcc, to which a command may add another source."""
    p.add_argument("--bc", choices=["periodic", "walls", "pressure"], default="periodic",
                   help="boundary condition (default periodic)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--size", metavar="NXxNY", help="periodic cell (bc periodic) or rectangular block, e.g. 40x40 (default)")
    g.add_argument("--hexagon", metavar="P", type=int, help="hexagon with P discs per edge")
    g.add_argument("--fcc", metavar="NXxNYxNZ", help="FCC spheres: periodic cell (bc periodic) or block of NX×NY×NZ "
                                                     "cubic cells, e.g. 12x12x12")
    p.add_argument("--alpha", type=float, default=None, help="disorder: δ uniform in [0, alpha] (default 0.01)")
    d = p.add_mutually_exclusive_group()
    d.add_argument("--seed", type=int, default=None, help="seed of the δ draw (default 0)")
    d.add_argument("--delta", metavar="FILE", help="δ from a .npy or text file, one value per disc")
    p.add_argument("--spawn-key", default=None, metavar="W0,W1,...",
                   help="spawn key of the seed's SeedSequence (reproduces a campaign sample: its file's seed_spawn_key)")
    return g


def _add_progress_json_arguments(p):
    """--progress / --no-progress (neither: None, the solver's own choice) and --json."""
    p.add_argument("--progress", dest="progress", action="store_true", default=None, help="force a progress bar")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def make_parser() -> argparse.ArgumentParser:
    from .solvers import available_methods, elastic_methods

    p = argparse.ArgumentParser(prog="forcechain", description="Exact equilibrium of rigid disc packings (Ouaguenouni & Roux).")
    p.add_argument("--version", action="version", version=f"forcechain {__version__}")
    p.add_argument("--traceback", action="store_true", help="show the full traceback on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("solve", help="solve one sample", description="Build one sample, apply a boundary condition and a load, solve and certify the equilibrium.")
    g = _add_lattice_sample_arguments(s)
    g.add_argument("--packing", metavar="FILE", help="any packing from a file (LAMMPS dump, GSD, text/CSV/NumPy)")
    s.add_argument("--stress", default=None, metavar="S11,S22,S12",
                   help="imposed stress, compression positive (default isotropic 1,1,0; in 3-D six numbers "
                        "S11,S22,S33,S23,S13,S12, default 1,1,1,0,0,0)")
    pk = s.add_argument_group("packing files (--packing FILE)")
    pk.add_argument("--format", choices=["lammps", "gsd", "text"], default=None, help="file format (default: from "
                                                                                      "the extension)")
    pk.add_argument("--cutoff", type=float, default=None, metavar="C", help="candidate contacts: pairs at most C mean "
                                                                             "diameters from touching (default 0.05)")
    pk.add_argument("--shrink", action="store_true", help="remove overlaps by the smallest uniform reduction of "
                                                          "every diameter (reported)")
    pk.add_argument("--wall-types", default=None, metavar="T1,T2", help="particle types that are walls (bc walls)")
    pk.add_argument("--wall-distance", type=float, default=None, metavar="D",
                    help="or: particles within D mean diameters of a box face are walls (bc walls)")
    pk.add_argument("--box", default=None, metavar="LX,LY[,LZ]", help="the box of a text file (periodic under bc "
                                                                      "periodic)")
    s.add_argument("--stiffness", type=_stiffness, default=None, metavar="KAPPA",
                   help="elastic contacts of stiffness level κ = k α / P (k = κ P / α); default: rigid")
    s.add_argument("--method", default="auto", choices=list(dict.fromkeys(available_methods() + elastic_methods())),
                   help="solver (default auto; clarabel: the reference of --stiffness)")
    s.add_argument("--tol", type=float, default=1e-8, help="certificate tolerance (default 1e-8)")
    s.add_argument("--option", action="append", metavar="KEY=VALUE", help="solver option, repeatable (e.g. xi=1/h)")
    _add_progress_json_arguments(s)
    s.add_argument("--out", metavar="FILE.h5", help="write the full solution as HDF5")
    s.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    s.set_defaults(func=cmd_solve)

    q = sub.add_parser("path", help="every rearrangement along a path of loads",
                       description="Trace the exact equilibrium along σ(t) = (1 − t) FROM + t TO, t in [0, 1]: the "
                                   "breakpoints where contacts open and close, and the strain on each interval.")
    _add_lattice_sample_arguments(q)
    q.add_argument("--from", dest="start", default=None, metavar="S11,S22,S12", required=True,
                   help="the load at t = 0 (six numbers in 3-D)")
    q.add_argument("--to", dest="end", default=None, metavar="S11,S22,S12", required=True,
                   help="the load at t = 1")
    q.add_argument("--method", default="auto", choices=available_methods(), help="solver of the cold start at t = 0 (default auto)")
    q.add_argument("--tol", type=float, default=1e-8, help="certificate tolerance (default 1e-8)")
    q.add_argument("--option", action="append", metavar="KEY=VALUE", help="option of the cold solve, repeatable")
    _add_progress_json_arguments(q)
    q.add_argument("--out", metavar="FILE.h5", help="write the path as HDF5 (the forces at each breakpoint)")
    q.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    q.set_defaults(func=cmd_path)

    c = sub.add_parser("campaign", help="run ensembles of samples", description="Campaigns: ensembles declared in TOML, run locally or on a Dask cluster, resumable.")
    csub = c.add_subparsers(dest="campaign_command", metavar="ACTION")
    cr = csub.add_parser("run", help="run (or resume) a campaign", description="Run every task of a campaign file; finished tasks are skipped, failed ones retried.")
    cr.add_argument("file", metavar="FILE", help="campaign TOML file")
    cr.add_argument("--store", required=True, metavar="DIR", help="result store directory")
    cr.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes (default: cores)")
    cr.add_argument("--scheduler", default=None, metavar="ADDRESS", help="existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    cr.add_argument("--extend", action="store_true", help="allow a store made by a different campaign file")
    cr.add_argument("--no-progress", dest="progress", action="store_false", default=True, help="no progress bar")
    cr.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    cr.set_defaults(func=cmd_campaign_run)
    cs = csub.add_parser("status", help="done / failed / pending counts", description="Count the finished, failed and pending tasks of a campaign.")
    cs.add_argument("file", metavar="FILE")
    cs.add_argument("--store", required=True, metavar="DIR")
    cs.add_argument("--json", action="store_true", help="print the counts as JSON")
    cs.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    cs.set_defaults(func=cmd_campaign_status)

    r = sub.add_parser("reproduce", help="recompute the paper's results and figures 1-7", description="Run the campaigns the paper needs and write report.html, report.md, fig1-7.png and summary.json.")
    r.add_argument("--scale", choices=["quick", "default", "paper", "large"], default="default", help="sizes and sample counts (default: default; docs/reproduction.md, \"Scales\")")
    r.add_argument("--out", default="reproduce_out", metavar="DIR", help="output directory (default reproduce_out)")
    r.add_argument("--workers", type=int, default=None, metavar="N")
    r.add_argument("--scheduler", default=None, metavar="ADDRESS")
    r.add_argument("--no-progress", dest="progress", action="store_false", default=True)
    r.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    r.set_defaults(func=cmd_reproduce)

    from .studies import STUDIES
    st = sub.add_parser("study", help="run a study beyond the paper (ensembles, analysis, report)",
                        description="Studies: " + "; ".join(f"{k}: {v[1]}" for k, v in STUDIES.items())
                        + ". Ensembles run through the campaign engine (rerun to resume).")
    st.add_argument("name", choices=sorted(STUDIES), help="the study")
    st.add_argument("--scale", default="default", help="sizes and sample counts (fcc: quick, default, large)")
    st.add_argument("--out", default=None, metavar="DIR", help="output directory (default study_NAME)")
    st.add_argument("--workers", type=int, default=None, metavar="N", help="local worker processes (default: cores)")
    st.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler to run on instead")
    st.add_argument("--no-progress", dest="progress", action="store_false", default=True)
    st.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    st.set_defaults(func=cmd_study)

    rp = sub.add_parser("response", help="ensemble response of a pile to a point force",
                        description="The response of piles on a rigid floor to a point force on a top disc: per-sample "
                                    "HDF5, summary.json (profiles at depths), figures and report.md.")
    rp.add_argument("--bc", choices=["walls", "pressure", "pile", "box"], default="walls",
                    help="walls: the paper's rigid walls, the bottom row the floor; pressure (= pile): the bottom row "
                         "fixed, the other sides free under the stress; box: bottom row and sides fixed")
    rg = rp.add_mutually_exclusive_group()
    rg.add_argument("--hexagon", metavar="P", type=int, default=None, help="hexagon with P discs per edge (default 40)")
    rg.add_argument("--size", metavar="NXxNY", default=None, help="or a rectangular block")
    rp.add_argument("--seed", type=int, default=1, help="seed of sample 0; sample i has seed + i (default 1)")
    rp.add_argument("--alpha", type=float, default=0.01, help="disorder (default 0.01)")
    rp.add_argument("--stress", default=None, metavar="S11,S22,S12", help="the pile's stress (default 1,1,0)")
    rp.add_argument("--disc", default="top", help="the loaded disc: an index or top (default top)")
    rp.add_argument("--force", default="0,-1", metavar="FX,FY", help="the point force (default 0,-1)")
    rp.add_argument("--samples", type=int, default=32, help="number of samples (default 32)")
    rp.add_argument("--scale", type=float, default=1e-3, help="scale of the finite re-solve where the active network "
                                                              "cannot carry the force (default 1e-3)")
    rp.add_argument("--depths", default=None, metavar="D1,D2,...", help="depths of the profiles in summary.json "
                                                                      "(default 2, 4, 8, … and the deepest row)")
    rp.add_argument("--method", default="auto", choices=available_methods(), help="solver (default auto)")
    rp.add_argument("--out", required=True, metavar="DIR", help="output directory")
    rp.add_argument("--no-progress", dest="progress", action="store_false", default=True, help="no progress bar")
    rp.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    rp.set_defaults(func=cmd_response)

    e = sub.add_parser("export", help="write a ParaView (VTK PolyData) file",
                       description="Export a solution file to VTK PolyData: particles as points (with their "
                                   "diameter), contacts as lines with their force, gap and active flag.")
    e.add_argument("file", metavar="FILE.h5", help="a solution file written by solve --out or a campaign")
    e.add_argument("--vtk", required=True, metavar="OUT.vtp",
                   help="the VTK file to write (ParaView steps: docs/howto/paraview.md)")
    e.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    e.set_defaults(func=cmd_export)

    pl = sub.add_parser("plot", help="quick look at a solution file", description="Draw a solution file (force network by default) to an image.")
    pl.add_argument("file", metavar="FILE.h5")
    pl.add_argument("-o", "--output", required=True, metavar="OUT.png")
    pl.add_argument("--kind", choices=["network", "sample", "pdf"], default="network")
    pl.add_argument("--traceback", action="store_true", help=argparse.SUPPRESS)
    pl.set_defaults(func=cmd_plot)
    return p


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    show_tb = "--traceback" in argv
    parser = make_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            if getattr(args, "command", None) == "campaign":
                parser.parse_args(["campaign", "--help"])
            parser.print_help()
            return EXIT_INPUT
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("forcechain: interrupted", file=sys.stderr)
        return 130
    except (ForceChainError, OSError) as exc:
        if show_tb:
            raise
        code = EXIT_INPUT if isinstance(exc, (InputError, FileNotFoundError)) else EXIT_OTHER
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"forcechain: error: {msg}", file=sys.stderr)
        return code
    except Exception as exc:  # noqa: BLE001 - one line unless --traceback
        if show_tb:
            raise
        print(f"forcechain: error: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} (use --traceback for details)", file=sys.stderr)
        return EXIT_OTHER


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
