"""``tropism section``: one steady cross-section drift problem (SI Eq. 27 with diffusion).

    tropism section --shape disk --radius A --k K --f FX FY --D D --Q Q --r0 R0 \\
        --c-in CIN --c-out COUT [--h H] --json
    tropism section --shape ellipse --a A --b B ...      tropism section --mesh FILE ...

prints ``{"M0": int A, "M1": int x1 A, "M2": int x2 A, "boundary": [oint A n1 ds,
oint A n2 ds], "dofs": N}`` (the contract), plus ``"wall_flux": D oint A n ds`` (finite at
``D = 0``, where ``oint A n ds`` itself is infinite: see ``tissue._drift``) and
``"D_solved"``. Disks and ellipses are meshed with a layer of nodes on the ring ``r = r0``
and wall-graded layers resolving the wall layer ``D/k``; a ``--mesh`` is used as it is.
Bad input raises :class:`ScenarioError` naming the option (one line, exit status 2).
"""

from __future__ import annotations

import json
import math

from coupling import ScenarioError

from ._cli_parts import add_command

__all__ = ["register"]

# tissue's parameter names -> the options a user typed
_OPTION = {"radius": "--radius", "a": "--a", "b": "--b", "h": "--h", "ring": "--r0",
           "r0": "--r0", "k": "--k", "Q": "--Q", "D": "--D", "C_in": "--c-in",
           "C_out": "--c-out", "f": "--f", "mesh": "--mesh", "wall_layer": "--h",
           "point": "--mesh"}


def register(subparsers) -> None:
    """Add the ``section`` subcommand to the ``tropism`` parser's subparsers."""
    p = add_command(
        subparsers, "section", "solve one steady cross-section drift problem (SI Eq. 27) "
                               "and print its moments",
        ("tropism section --shape disk --radius 1 --k 0.1 --f 0 1 --D 0 --Q 1 --r0 0.5 "
         "--c-in 1 --c-out 0.5 --json",
         "tropism section --shape ellipse --a 1 --b 0.5 --k 1 --f 1 0 --D 0.01 --Q 40 "
         "--r0 0.25 --c-in 1 --c-out 0.5",
         "tropism section --mesh section.msh --k 1 --f 0 1 --Q 40 --r0 0.01 --c-in 1 "
         "--c-out 0.5 --json"),
        description="Solve SI Eq. 27 on one cross-section, div(-D grad A + k A f) = -Q A + "
                    "C_in delta(r - r0) - C_out delta(x), no-flux wall, and print its "
                    "moments M0 = int A, M1 = int x1 A, M2 = int x2 A (closed form at D = 0: "
                    "M_i = k f_i (C_in - C_out)/Q^2).")
    g = p.add_argument_group("section")
    g.add_argument("--shape", choices=("disk", "ellipse"),
                   help="section shape (default disk; not with --mesh)")
    g.add_argument("--radius", type=float, help="disk radius a")
    g.add_argument("--a", type=float, help="ellipse semi-axis along d1")
    g.add_argument("--b", type=float, help="ellipse semi-axis along d2")
    g.add_argument("--mesh", help="a triangle mesh file read by meshio (instead of --shape)")
    g.add_argument("--h", type=float, help="mesh size (default: the smallest semi-axis / 20)")
    t = p.add_argument_group("transport (SI Eq. 27)")
    t.add_argument("--k", type=float, required=True, help="drift rate k")
    t.add_argument("--f", type=float, nargs=2, required=True, metavar=("FX", "FY"),
                   help="f = (g.d1, g.d2), |f| <= 1")
    t.add_argument("--D", type=float, default=0.0, help="diffusivity (default 0)")
    t.add_argument("--Q", type=float, required=True, help="turnover Q > 0")
    t.add_argument("--r0", type=float, required=True, help="radius of the ring source")
    t.add_argument("--c-in", type=float, required=True, help="ring source total per section")
    t.add_argument("--c-out", type=float, required=True, help="central sink total per section")
    g.add_argument("--order", type=int, choices=(1, 2), default=1,
                   help="finite elements: 1 (P1) or 2 (P2, curved; at equal accuracy of the "
                        "moments far fewer dofs)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_section, interrupted="nothing was written: the section solve "
                                                "prints its result when it ends")


def _finite(option: str, value: float | None) -> float | None:
    if value is not None and not math.isfinite(value):
        raise ScenarioError(option, f"must be a finite number, got {value}")
    return value


def _section(args, wall_layer_for):
    import tissue

    # an option the chosen shape does not use would be ignored: refused instead
    shape = args.shape or "disk"
    unused = {"mesh": ("--shape", "--h", "--radius", "--a", "--b"), "disk": ("--a", "--b"),
              "ellipse": ("--radius",)}["mesh" if args.mesh is not None else shape]
    for opt in unused:
        if getattr(args, opt.lstrip("-")) is not None:
            what = "--mesh" if args.mesh is not None else f"--shape {shape}"
            raise ScenarioError(opt, f"is not used with {what}" + (
                " (the mesh file is the section)" if opt == "--shape" else ""))
    if args.mesh is not None:
        return tissue.from_mesh(args.mesh)
    if shape == "disk":
        if args.radius is None:
            raise ScenarioError("--radius", "required for --shape disk")
        sizes = (("--radius", args.radius),)
    else:
        sizes = (("--a", args.a), ("--b", args.b))
        for opt, v in sizes:
            if v is None:
                raise ScenarioError(opt, "required for --shape ellipse")
    for opt, v in sizes:  # before the default h is derived from them
        if not v > 0:
            raise ScenarioError(opt, f"must be > 0, got {v}")
    size = min(v for _, v in sizes)
    h = args.h if args.h is not None else size / 20.0
    wl = wall_layer_for(h)
    if shape == "disk":
        return tissue.disk(args.radius, h, ring=args.r0, wall_layer=wl)
    return tissue.ellipse(args.a, args.b, h, ring=args.r0, wall_layer=wl)


def _cmd_section(args) -> int:
    import tissue

    for opt in ("radius", "a", "b", "h", "k", "D", "Q", "r0", "c_in", "c_out"):
        _finite("--" + opt.replace("_", "-"), getattr(args, opt))
    for v in args.f:
        _finite("--f", v)
    if math.hypot(*args.f) > 1.0 + 1e-12:
        raise ScenarioError("--f", f"|f| must be <= 1 (f = (g.d1, g.d2) of a unit g), "
                                   f"got {math.hypot(*args.f):.6g}")
    if args.h is not None and not args.h > 0:
        raise ScenarioError("--h", f"must be > 0, got {args.h}")
    try:
        params = tissue.DriftParams(k=args.k, Q=args.Q, r0=args.r0, C_in=args.c_in,
                                    C_out=args.c_out, D=args.D)

        def wall_layer_for(h):
            # first layer thinner than half the wall layer D/k (or than what D_res needs)
            return tissue.wall_layer(params.D, params.k, h)

        section = _section(args, wall_layer_for)
        sol = tissue.solve_drift(section, params, args.f, order=args.order)
    except tissue.TissueError as err:
        raise ScenarioError(_OPTION.get(err.key, err.key), err.detail) from err
    out = {"M0": sol.M0, "M1": sol.M1, "M2": sol.M2,
           "boundary": [float(sol.boundary[0]), float(sol.boundary[1])], "dofs": sol.dofs,
           "wall_flux": [float(sol.wall_flux[0]), float(sol.wall_flux[1])],
           "D_solved": list(sol.D_solved)}
    if args.json:
        print(json.dumps(out))
    else:
        dC = params.C_in - params.C_out
        closed = params.k * dC / params.Q / params.Q  # (Q**2 raises past 1e154)
        print(f"{section.kind}: {sol.dofs} dofs, area {section.area:.6g}, "
              f"I1 {section.I1:.6g}, I2 {section.I2:.6g}")
        print(f"M0 = {sol.M0:.10g}   (C_in - C_out)/Q = {dC / params.Q:.10g}")
        for i in (1, 2):
            print(f"M{i} = {out[f'M{i}']:.10g}   closed form k f{i} (C_in - C_out)/Q^2 = "
                  f"{closed * args.f[i - 1]:.10g}")
        print(f"wall: oint A n ds = {out['boundary']}, D oint A n ds = {out['wall_flux']}")
    return 0
