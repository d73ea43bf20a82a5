"""Hostile corpus, case files: keys and typos, types and ranges, numbers, formulas and
geometry (each entry: the input and the outcome it must have)."""

from __future__ import annotations

import numpy as np

from .corpus import RECT, Entry, case, check

# -- case-file keys: typos (did you mean), unknown keys, types, ranges -----------------------

def _typos(word: str) -> list[str]:
    out = {word[:-1], word[1:] if len(word) > 4 else word + "s", word[0] + word[2:],
           word[:2] + word[3:] + word[2] if len(word) > 3 else word + "x"}
    return sorted(t for t in out if t != word and t)


SECTION_KEYS = {
    "domain": ("bounds", "vertices", "center", "radius", "inner", "outer", "region", "shrink"),
    "verdict": ("area_threshold", "coarse_graining_scale", "grid_points",
                "definite_tolerance", "maps"),
    "case": ("description",),
}


def key_entries() -> list[Entry]:
    out = []
    for section, keys in SECTION_KEYS.items():
        for key in keys:
            for typo in _typos(key)[:2]:
                text = case(extra=f"[{section}]\n{typo} = 1.0\n") if section == "verdict" \
                    else case(domain=RECT + f"\n{typo} = 1.0")
                if section == "case":
                    text = case().replace('[case]\nname = "hostile"',
                                        f'[case]\nname = "hostile"\n{typo} = "x"')
                out.append(check(f"typo [{section}] {typo}", text, 2,
                                 f"did you mean {key!r}?"))
    # typos of a plugin section's required key: named with the missing key
    for section, key, value in (("solver", "backend", "fd"), ("fabric", "estimator",
                                                              "expression")):
        for typo in _typos(key):
            text = case().replace(f'{key} = "{value}"', f'{typo} = "{value}"')
            out.append(check(f"required {section}.{typo}", text, 2,
                             f"the table has {typo!r}, not a key it knows (did you mean "
                             f"{key!r}?)"))
    # typos of plugin keys: the plugin's own Params
    for typo in ("hh", "residual_tl", "residualtol"):
        out.append(check(f"fd key {typo}", case(solver=f'backend = "fd"\nh = 0.25\n{typo} = 1'),
                         2, "unknown key"))
    for typo in ("Fxxx", "Fyx", "fxx"):
        out.append(check(f"fabric key {typo}", case(fabric=f'Fxx = "1"\nFyy = "1"\n{typo} = 1'),
                         2, "unknown key"))
    out += [
        check("unknown section", case(extra="[solverr]\nx = 1\n"), 2, "solverr"),
        check("missing domain", case().replace(RECT, "").replace("[domain]\n", ""), 2,
              "[domain]: missing required key"),
        check("missing fabric", case().replace('[fabric]\nestimator = "expression"\n'
                                               'Fxx = "1.0"\nFyy = "1.0"\n', ""), 2,
              "[fabric]: missing required key"),
        check("unknown estimator", case(estimator="expresion"), 2,
              "unknown fabric estimator 'expresion'"),
        check("unknown backend", case(solver='backend = "fdd"\nh = 0.25'), 2,
              "unknown backend 'fdd'"),
        check("unknown format", case().replace('formats = ["json"]', 'formats = ["jsn"]'), 2,
              "unknown output format 'jsn'"),
        check("bad shape", case(domain='shape = "square"'), 2, "[domain] shape"),
        check("shape needs keys", case(domain='shape = "disk"\ncenter = [0.0, 0.0]'), 2,
              "needs key(s) radius"),
        check("key not for shape", case(domain=RECT + "\nradius = 1.0"), 2,
              "do not apply"),
        check("case name escapes", case().replace('name = "hostile"', 'name = "../x"'), 2,
              "is not a plain name"),
        check("case name empty", case().replace('name = "hostile"', 'name = ""'), 2,
              "is not a plain name"),
        check("loading kind", case(loading='[loading]\nkind = "magic"'), 2, "[loading] kind"),
        check("psi without exact", case(loading='[loading]\nkind = "uniform"\npsi = "x"\n'
                                        'stress = { xx = 1.0, yy = 2.0, xy = 0.0 }'), 2,
              'psi applies only to kind = "exact"'),
        check("uniform without stress", case(loading='[loading]\nkind = "uniform"'), 2,
              'kind = "uniform" needs stress'),
        check("stress missing xy", case(loading='[loading]\nkind = "uniform"\n'
                                        'stress = { xx = 1.0, yy = 2.0 }'), 2,
              "[loading.stress] xy: missing required key"),
        check("solver without loading", case(loading=""), 2,
              "a [solver] section needs a [loading] section"),
        check("probe with loading", case(extra="[probe]\nwidth = 0.1\n"), 2,
              "[probe] makes its own loads"),
        check("discrete without packing", case(extra="[discrete]\n"), 2,
              "[discrete] needs a [packing] section"),
        check("output options unknown format", case(extra="[output.png]\ndpi = 10\n"), 2,
              "options for 'png', which is not in output.formats"),
        check("toml syntax", "[case\nname = 1\n", 2, "not valid TOML"),
        check("toml duplicate key", case() + "[case]\nname = \"again\"\n", 2, "not valid TOML"),
    ]
    return out


TYPED = [  # (section text to add or replace, fragment)
    ("[verdict]\ngrid_points = \"80\"", "[verdict] grid_points: Input should be a valid integer"),
    ("[verdict]\ngrid_points = 80.5", "[verdict] grid_points"),
    ("[verdict]\ngrid_points = 1", "greater than or equal to 8"),
    ("[verdict]\ngrid_points = 1000000000", "less than or equal to 2000"),
    ("[verdict]\narea_threshold = 2.0", "[verdict] area_threshold"),
    ("[verdict]\narea_threshold = 0.0", "[verdict] area_threshold"),
    ("[verdict]\ndefinite_tolerance = 0.0", "[verdict] definite_tolerance"),
    ("[verdict]\ndefinite_tolerance = nan", "[verdict] definite_tolerance"),
    ("[verdict]\nmaps = \"yes\"", "[verdict] maps: Input should be a valid boolean"),
    ("[verdict]\ncoarse_graining_scale = -1.0", "[verdict] coarse_graining_scale"),
    ("[verdict.saint_venant]\nperiods = 1", "[verdict.saint_venant] periods"),
    ("[verdict.saint_venant]\nperiods = 5000", "[verdict.saint_venant] periods"),
    ("[verdict.saint_venant]\nperiods = 1000", "periods = 1000 make the wavelength 0.001, "
     "below 4 mesh sizes"),
    ("[verdict.saint_venant]\nperiods = 2", "periods = 2 make the wavelength 0.5, below 4 "
     "mesh sizes (0.25 each"),
    ("[verdict.saint_venant]\npressure = -1.0", "[verdict.saint_venant] pressure"),
    ("[verdict.saint_venant]\nside = \"middle\"", "[verdict.saint_venant] side"),
    ("[verdict.point_load]\nwidth = 0.0", "[verdict.point_load] width"),
    ("[verdict.point_load]\nwidth = 0.1\nprofile_points = 10", "profile_points"),
    ("[verdict.point_load]\nwidth = 0.1\nprofile_points = 100000000", "profile_points"),
    ("[verdict.point_load]\nwidth = 0.1\nposition = 1.5", "[verdict.point_load] position"),
    ("[verdict.point_load]\nwidth = 5.0", "does not fit on the top side"),
    ("[verdict.point_load]\nwidth = 0.1\ndepths = [2.0]", "depths must lie strictly"),
    ("[verdict.point_load]\nwidth = 0.1\non = [\"grains\"]", "on = 'grains' needs a [packing]"),
]


def typed_entries() -> list[Entry]:
    out = [check(f"typed {k}", case(extra=text + "\n"), 2, frag) for k, (text, frag)
           in enumerate(TYPED)]
    solver = [("h = \"0.25\"", "[solver] h"), ("h = 0.0", "[solver] h"),
              ("h = -1.0", "[solver] h"), ("h = inf", "[solver] h: Input should be a finite"),
              ("h = nan", "[solver] h: Input should be a finite"),
              ("h = 2.0", "is coarser than the domain"),
              ("h = 1e-5", "more than max_unknowns"),
              ("h = 0.25\nmax_unknowns = 0", "[solver] max_unknowns"),
              ("h = 0.25\nmax_unknowns = 1.5", "[solver] max_unknowns"),
              ("h = 0.05\nmax_unknowns = 10", "more than max_unknowns = 10"),
              ("h = 0.25\nmesh_time_limit = 0.0", "[solver] mesh_time_limit"),
              ("h = 0.25\nmesh_time_limit = -5.0", "[solver] mesh_time_limit"),
              ("h = 0.25\nresidual_tol = 0.0", "residual_tol"),
              ("h = true", "[solver] h"), ("h = [0.25]", "[solver] h")]
    mfem = [("h = 0.25\nrefine = [[0.5, 0.5]]\nrefine_h = 1e-9", "is finer than h/1000"),
            ("h = 0.25\ntarget_error = 1e-300", "[solver] target_error"),
            ("h = 0.25\norder = 99", "[solver] order"), ("h = 0.25\nchunk = 1", "chunk")]
    out += [check(f"mfem {t}", case(solver=f'backend = "mfem"\n{t}'), 2, f,
                  needs=("mfem", "gmsh")) for t, f in mfem]
    out.append(Entry("mfem target_error beyond max_unknowns", {"case.toml": case(
        fabric='Fxx = "1 + 0.5*x"\nFyy = "1.0"', loading='[loading]\nkind = "exact"\n'
        'psi = "exp(x)*sin(3*y)"', solver='backend = "mfem"\nh = 0.5\norder = 2\n'
        'target_error = 1e-11\nmax_unknowns = 3000')}, ["run", "case.toml", "--no-cache"], 2,
        "target_error = 1e-11: the solve at p = ", needs=("mfem", "gmsh")))
    out += [check(f"solver {t}", case(solver=f'backend = "fd"\n{t}'), 2, f) for t, f in solver]
    numbers = [("bounds = [0.0, 0.0, nan, 1.0]", "[domain] bounds[2]: Input should be a finite"),
               ("bounds = [0.0, 0.0, inf, 1.0]", "[domain] bounds[2]: Input should be a finite"),
               ("bounds = [0.0, 0.0, 1.0]", "[domain] bounds"),
               ("bounds = [1.0, 0.0, 0.0, 1.0]", "with xmax > xmin"),
               ("bounds = [0.0, 0.0, 1.0, 1e-200]", "not a usable finite size"),
               ("bounds = [0.0, 0.0, 1e300, 1e300]", "more than max_unknowns"),
               ('bounds = ["0", 0.0, 1.0, 1.0]', "[domain] bounds[0]"),
               ("bounds = 1.0", "[domain] bounds")]
    out += [check(f"numbers {t}", case(domain=f'shape = "rectangle"\n{t}'), 2, f)
            for t, f in numbers]
    stress = [("{ xx = inf, yy = 2.0, xy = 0.0 }", "[loading.stress] xx: Input should be a finite"),
              ("{ xx = nan, yy = 2.0, xy = 0.0 }", "[loading.stress] xx"),
              ("{ xx = \"1\", yy = 2.0, xy = 0.0 }", "[loading.stress] xx"),
              ("{ xx = 1.0, yy = 2.0, xy = 0.0, zz = 1.0 }", "[loading.stress] zz: unknown key"),
              ("{ xx = 1.0, yy = 2.0, xyy = 0.0 }", "did you mean 'xy'?")]
    out += [check(f"stress {t}", case(loading=f'[loading]\nkind = "uniform"\nstress = {t}'), 2,
                  f) for t, f in stress]
    return out


# -- formulas -------------------------------------------------------------------------------

FORMULAS = [
    ('"__import__(\'os\').system(\'touch PWNED\')"', "[fabric] Fxx"),
    ('"x.__class__"', "[fabric] Fxx"), ('"(lambda: 1)()"', "[fabric] Fxx"),
    ('"[1, 2]"', "[fabric] Fxx"), ('"1 if x else 2"', "[fabric] Fxx"),
    ('"open(\'/etc/passwd\')"', "[fabric] Fxx"), ('"exec(\'1\')"', "[fabric] Fxx"),
    ('"eval(\'1\')"', "[fabric] Fxx"), ('"getattr(x, \'y\')"', "[fabric] Fxx"),
    ('"x @ y"', "[fabric] Fxx"), ('"foo(x)"', "[fabric] Fxx"), ('"z + 1"', "[fabric] Fxx"),
    ('"theta"', "[fabric] Fxx"), ('"x +"', "syntax error"), ('""', "[fabric] Fxx"),
    ('"   "', "[fabric] Fxx"), ('"9**9**9**9"', "is too large"), ('"x**(10**10)"', "exponent"),
    ('"1' + "0" * 400 + '"', "a number is too large"), ('"0/0"', "not finite"),
    ("nan", "expected a finite number"), ("inf", "expected a finite number"),
    ("true", "[fabric] Fxx"), ("[1.0]", "[fabric] Fxx"), ("{ a = 1 }", "[fabric] Fxx"),
    ('"sqrt(x - 2)"', "is NaN at (x, y) = ("), ('"log(x)"', "is infinite (-inf)"),
    ('"1/(x - 0.5)**2"', "is infinite (inf) at (x, y) = (0.5, "),
    ('"(-8)**(1/3)"', "is complex ("), ('"sqrt(x)"', "twice differentiable"),
    ('"exp(1000*x)"', "[fabric] Fxx"), ('"1e200*x"', "[fabric] Fxx"),
    ('"' + "sin(" * 12 + "x" + ")" * 12 + '"', "more than 8 nested function calls"),
    ('"' + "(" * 150 + "x" + ")" * 150 + '"', "[solver] refused"),   # just x
    ('"' + "-" * 150 + "x" + '"', "nested more than MAX_DEPTH = 100"),
    ('"' + "+".join(["x"] * 16001) + '"', "longer than MAX_LENGTH = 32,000 characters"),
    ('"' + "-x" * 12000 + '"', "[fabric] Fxx"),
    ('"x\\u0000"', "[fabric] Fxx"), ('"1_000"', None), ('"0x10"', None),   # Python's numbers
    ('"1j"', "[fabric] Fxx"), ('"x; import os"', "[fabric] Fxx"),
    ('"x if True else y"', "[fabric] Fxx"), ('"x == y"', "[fabric] Fxx"),
    ('"-1.0"', "[solver] refused: type mixed"),
    ('"2 + 1e-3/(x - sqrt(2)/2)"', "divides by x - sqrt(2)/2, which changes sign inside"),
    ('"2 + 1e-6/(x**2 + y**2 - 0.5)"', "which changes sign inside the domain"),
    ('"2 + 1/(x + 3)"', None), ('"2 + x/(1 + y**2)"', None),
]


def formula_entries() -> list[Entry]:
    out = []
    for k, (fxx, frag) in enumerate(FORMULAS):
        code = 2
        code, frag = (0, "ok (case 'hostile')") if frag is None else (2, frag)
        out.append(check(f"formula {k} {fxx[:30]}", case(fabric=f"Fxx = {fxx}\nFyy = \"1.0\""),
                         code, frag))
    # long but real: a manufactured source of ~20 kB is accepted
    big = " + ".join(f"{(k % 7) + 1}*x**{k % 5}*y**{k % 3}*cos({k % 4}*x)" for k in range(700))
    out.append(check("formula 20 kB accepted", case(
        fabric=f'Fxx = "2 + 1e-9*({big})"\nFyy = "2.0"'), 0, "ok (case 'hostile')"))
    loads = [
        ('[loading]\nkind = "exact"\npsi = "sqrt(x - 3)"', "[loading] psi"),
        ('[loading]\nkind = "exact"\npsi = "x**2"\nrhs = "log(x - 0.5)"', "[loading] rhs"),
        ('[loading]\nkind = "exact"\npsi = "x**1.5"', "psi_xx"),
        ('[loading]\nkind = "exact"', 'kind = "exact" needs key psi'),
        ('[loading]\nkind = "traction"\n[loading.top]\nty = "1/(x - 0.3)"\n[loading.bottom]\n'
         'ty = "-1/(x - 0.3)"', "cannot be integrated along part 'top'"),
        ('[loading]\nkind = "traction"\n[loading.top]\nty = 1.0', "net force"),
        ('[loading]\nkind = "traction"\n[loading.middle]\nty = 1.0',
         "unknown boundary part 'middle'"),
        ('[loading]\nkind = "traction"\n[loading.top]\nty = "theta"\n[loading.bottom]\n'
         'ty = "-theta"', "theta (the polar angle) applies only to curved"),
        ('[loading]\nkind = "traction"\ntop = 1.0', "expected a table with tx and ty"),
        ('[loading]\nkind = "traction"\n[loading.top]\ntz = 1.0', "[loading.top] tz"),
        ('[loading]\nkind = "packing"', '[loading] kind = "packing" needs a [packing]'),
        ('[loading]\nkind = "exact"\npsi = "x**2/(y - pi/5)"', "[loading] psi: 'x**2/(y - pi/5)' "
         "divides by y - pi/5"),
    ]
    out += [check(f"load {k}", case(loading=text), 2, frag) for k, (text, frag)
            in enumerate(loads)]
    return out


# -- geometry -------------------------------------------------------------------------------

def _poly(v) -> str:
    return 'shape = "polygon"\nvertices = [' + ", ".join(f"[{a!r}, {b!r}]" for a, b in v) + "]"


def geometry_entries() -> list[Entry]:
    t = np.linspace(0, 2 * np.pi, 10_000, endpoint=False)
    circle = [(round(float(np.cos(a)), 12), round(float(np.sin(a)), 12)) for a in t]
    polys = [
        ([(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)], 2, "crosses edge 2"),
        ([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0)], 2, "repeats vertex 1"),
        ([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)], 2, "zero area"),
        ([(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (0.0, 1.0)], 2, "collinear"),
        ([(0.0, 0.0), (0.0, 1.0), (1.0, 0.0)], 2, "counter-clockwise"),
        ([(0.0, 0.0), (1.0, 0.0)], 2, "at least 3 vertices"),
        ([(0.0, 0.0), (1.0, 0.0), (float("nan"), 1.0)], 2, "finite"),
        (circle, 0, "ok (case 'hostile')"),
        (circle[:5000] + circle[5000:][::-1], 2, "[domain]"),
    ]
    out = []
    for k, (v, code, frag) in enumerate(polys):
        text = _poly(v).replace("nan", "nan")
        out.append(check(f"polygon {k} ({len(v)} vertices)", case(
            domain=text, solver='backend = "mfem"\nh = 0.25'), code, frag,
            needs=("mfem", "gmsh")))
    shapes = [('shape = "disk"\ncenter = [0.0, 0.0]\nradius = 0.0', "[domain] radius"),
              ('shape = "disk"\ncenter = [0.0, 0.0]\nradius = -1.0', "[domain] radius"),
              ('shape = "disk"\ncenter = [0.0]\nradius = 1.0', "[domain] center"),
              ('shape = "annulus"\ncenter = [0.0, 0.0]\ninner = 2.0\nouter = 1.0',
               "must be smaller than outer"),
              ('shape = "file"\nfile = "nope.msh"', "does not exist"),
              ('shape = "file"\nfile = "x.xyz"', "no installed domain reader takes .xyz"),
              ('shape = "file"\nfile = "/dev/null"', "not a regular file"),
              ('shape = "packing"', 'shape = "packing" needs a [packing] section')]
    files = {"x.xyz": "1 2 3\n"}
    mfem = 'backend = "mfem"\nh = 0.25'
    out += [check(f"shape {k}", case(domain=t_, solver=mfem), 2, f, files=files,
                  needs=("mfem", "gmsh")) for k, (t_, f) in enumerate(shapes)]
    return out
