"""``netlqr figure decay [SPEC | --example KIND] [--controller K0|K_star] [--K0 FILE] [--out PREFIX] [--format LIST]``.

The measured ``eps_i(kappa)`` with its envelope fit and the rates the decay
lemmas promise, and the localized gradient error against ``kappa``
(:mod:`netlqr_theory.decay_figure`).  Files go to ``--out PREFIX`` (default
``netlqr_decay`` in the working directory); an existing file that git tracks
is refused unless ``--force``.
"""
from __future__ import annotations

import argparse

from ._common import add_system_arguments, load_system_from_args, parse_int_list, print_json, write_figure


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_system_arguments(p)
    p.add_argument("--controller", choices=("K0", "K_star"), default="K0",
                   help="which controller: the spec's K0 (default) or the LQR optimum K_star")
    p.add_argument("--K0", metavar="FILE", default=None,
                   help="take K0 from this spec file instead (for example the output of netlqr controllers "
                        "SPEC --save K0.json); it must describe a system of the same dimensions")
    p.add_argument("--kappas", metavar="LIST", default=None,
                   help="kappa values, comma-separated (default 0 .. largest distance)")
    p.add_argument("--r", type=int, default=None,
                   help="control range of the projected gradient in the right panel (default: the diameter)")
    p.add_argument("--t-max", type=int, default=20, metavar="T",
                   help="powers of A - BK and walk lengths up to T checked by the lemmas' hypotheses (default 20, "
                        "as in verify's decay section)")
    p.add_argument("--out", default="netlqr_decay", metavar="PREFIX",
                   help="writes PREFIX.png, PREFIX.pdf and PREFIX.csv (those in --format), each with its "
                        "provenance (default netlqr_decay in the working directory)")
    p.add_argument("--format", default="png,pdf,csv", metavar="LIST",
                   help="files to write: png, pdf, csv, comma-separated (default all three)")
    p.add_argument("--force", action="store_true", help="overwrite output files that git tracks")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from netlqr_theory._output import check_figure_prefix, check_overwrite
    from netlqr_theory.decay_figure import FORMATS, csv_text, make_decay_figure
    from netlqr_theory.errors import InputError
    from netlqr_theory.provenance import current_command, provenance

    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    bad = [f for f in formats if f not in FORMATS]
    if not formats or bad:
        raise InputError(f"--format {args.format!r}: choose from {', '.join(FORMATS)} (comma-separated)",
                         culprit="--format")
    if args.r is not None and args.r < 0:
        raise InputError(f"--r must be a non-negative integer, got {args.r}", culprit="--r")
    if not 1 <= args.t_max <= 200:
        raise InputError(f"--t-max must be an integer from 1 to 200, got {args.t_max}", culprit="--t-max")
    if args.K0 is not None and args.controller != "K0":
        raise InputError("--K0 FILE gives the controller K0; it does not combine with --controller K_star",
                         culprit="--K0")
    kappas = parse_int_list(args.kappas, "--kappas") if args.kappas is not None else None
    check_figure_prefix(args.out, "--out")                     # before any work
    check_overwrite([f"{args.out}.{f}" for f in formats], force=args.force)
    system = load_system_from_args(args)
    name = args.controller
    if args.K0 is not None:
        from netlqr_theory.spec import load_system

        other = load_system(args.K0)
        if (other.d_u, other.d_x) != (system.d_u, system.d_x):
            raise InputError(f"--K0 {args.K0}: its K0 is {other.d_u}x{other.d_x} but the system needs "
                             f"{system.d_u}x{system.d_x}", culprit="--K0")
        K = other.K0
        name = f"K0 of {args.K0}"
    elif args.controller == "K_star":
        from netlqr_theory.lqr import optimal_controller

        K = optimal_controller(system).K
    else:
        K = system.K0
    prov = provenance(system=system, spec_path=args.spec or None, command=current_command())
    out = make_decay_figure(system, K, controller=name, provenance=prov, kappas=kappas, r=args.r,
                            t_max=args.t_max)
    out["files"] = write_figure(out["figure"], args.out, formats=formats, provenance=prov,
                                csv=csv_text(out["data"], provenance=prov) if "csv" in formats else None)
    d = out["data"]
    summary = {"system": d.system_name, "controller": d.controller, "spectral_radius": d.spectral_radius,
               "t_max": args.t_max,
               "ed": d.ed.to_dict(), "gradient_error": d.gradient.to_dict(),
               "lemma_bounds": [{"label": b.label, "verdict": b.verdict, "rho": b.rho, "C": b.C,
                                 "drawn": b.drawn, "note": b.note} for b in d.lemma_bounds],
               "files": out["files"], "provenance": prov}
    if args.json:
        print_json(summary)
        return 0
    ed, ge = d.ed, d.gradient
    fit = "no decay fitted" if ed.rho is None else f"C = {ed.C:.4g}, rho = {ed.rho:.4g}"
    gfit = "no decay fitted" if ge.rho is None else f"C = {ge.C:.4g}, rho = {ge.rho:.4g}"
    print(f"decay of {d.system_name}, controller {d.controller} (rho(A - B K) = {d.spectral_radius:.6g})")
    print(f"  max_i eps_i(kappa) <= C rho^(kappa+1): {fit} (fit, floating point, uncertified)")
    print(f"  localized gradient error envelope:     {gfit} (fit, floating point, uncertified)")
    for b in d.lemma_bounds:
        rate = "-" if b.rho is None else f"{b.rho:.4g}"
        print(f"  {b.label}: hypotheses {b.verdict}, rate {rate}; {'drawn' if b.drawn else 'not drawn'} "
              f"({b.note})")
    for f in out["files"]:
        print(f"wrote {f}")
    return 0
