"""Hostile corpus, files and surroundings: gmsh scripts and mesh files, packing files and
synthetic packings, output folders, environment budgets, sweep files, the command line and
`stressgeo report`, misbehaving plugins (patches applied by test_corpus.py)."""

from __future__ import annotations

import json

from .corpus import Entry, case, check

GEO = ("Point(1) = {0,0,0};\nPoint(2) = {1,0,0};\nPoint(3) = {1,1,0};\n"
       "Line(1) = {1,2};\nLine(2) = {2,3};\nLine(3) = {3,1};\n")

GEO_BAD = [
    ('SystemCall "touch PWNED";\n', "SystemCall runs a shell command"),
    ('NonBlockingSystemCall "touch PWNED";\n', "runs a shell command"),
    ('OnelabRun("x", "touch PWNED");\n', "OnelabRun runs a program"),
    ('Include "other.geo";\n', "Include reads another file"),
    ('Merge "other.msh";\n', "Merge reads another file"),
    ('ShapeFromFile("a.step");\n', "reads another file"),
    ('Save "PWNED.msh";\n', "Save writes a file"),
    ('Print "PWNED.png";\n', "Print writes a file"),
    ('Printf("x") > "PWNED";\n', "Printf > writes a file"),
    ('Printf("x") >> "PWNED";\n', "Printf > writes a file"),
    ('CreateDir "PWNED";\n', "creates a folder"),
    ("While (1)\nEndWhile\n", "While is a loop without a bound"),
    ("Macro M\nCall M;\nReturn\n", "Macro defines a macro"),
    ("Function M\nReturn\n", "defines a macro"),
    ("Call M;\n", "Call calls a macro"),
    ("Exit;\n", "Exit stops gmsh"), ("Abort;\n", "Abort stops gmsh"),
    ("Sleep 100;\n", "Sleep waits"),
    ("Plugin(Crack).Run;\n", "Plugin runs a gmsh plugin"),
    ("Mesh 2;\n", "meshes inside the script"),
    ("RefineMesh;\n", "meshes inside the script"),
    ("OptimizeMesh;\n", "meshes inside the script"),
    ('SetNumber("a", 1);\n', "sets a ONELAB parameter"),
    ("General.Terminal = 1;\n", "General sets gmsh's general options"),
    ('Solver.Executable0 = "sh";\n', "Solver sets up an external solver"),
    ("View[0].Visible = 1;\n", "View works on post-processing views"),
    ("Draw;\n", "Draw works on the graphical interface"),
    ("For i In {1:1e12}\nEndFor\n", "the For loop runs 1e+12 times"),
    ("For (1:100000)\nEndFor\n", "more than 10,000"),
    ("For i In {1:200}\nFor j In {1:200}\nEndFor\nEndFor\n", "more than 10,000 iterations"),
    ("For i In {1:n}\nEndFor\n", "is not known before the script runs"),
    ("For i In {1:10:0}\nEndFor\n", "For loop runs inf times"),
    ("x = {1:1e9};\n", "has 1e+09 values"),
    ("For i In {1:3}\n", "a For block is not closed"),
    ("EndFor\n", "EndFor without For"), ("EndIf\n", "EndIf without If"),
    ("If (1)\n", "a If block is not closed"),
    ("Point(9) = {0,0,0}\n", "gmsh rejects the script"),
    ("Point(9) = {0,0,0;\n", "is not closed"),
    ("/* open comment\n", "comment is not closed"),
    ('x = "open string;\n', "string is not closed"),
    ("x = 1 $ 2;\n", "unexpected character '$'"),
    ("hello world;\n", "is not a geometry statement"),
    ("1 + 2;\n", "is not a geometry statement"),
    ('a = {1, SystemCall};\n', "SystemCall runs a shell command"),
    ("Point(1) = {0, 0, 0, GetValue(\"x\", 1)};\n", "[domain] file"),
]


def _two_squares(inner: bool = False) -> str:
    """A gmsh 2.2 mesh of two boundary loops: side by side, or one inside the other."""
    b = [(0.4, 0.4), (0.6, 0.4), (0.6, 0.6), (0.4, 0.6)] if inner else \
        [(2, 0), (3, 0), (3, 1), (2, 1)]
    pts = [(0, 0), (1, 0), (1, 1), (0, 1), *b]
    nodes = "".join(f"{k + 1} {x} {y} 0\n" for k, (x, y) in enumerate(pts))
    lines = [(1, 2), (2, 3), (3, 4), (4, 1), (5, 6), (6, 7), (7, 8), (8, 5)]
    elems = "".join(f"{k + 1} 1 2 0 0 {a} {c}\n" for k, (a, c) in enumerate(lines))
    return (f"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n{len(pts)}\n{nodes}$EndNodes\n"
            f"$Elements\n{len(lines)}\n{elems}$EndElements\n")


def _flat_triangle() -> str:
    """A unit square of two triangles and a third of zero area along its bottom side."""
    pts = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0)]
    nodes = "".join(f"{k + 1} {x} {y} 0\n" for k, (x, y) in enumerate(pts))
    tris = [(1, 2, 3), (1, 3, 4), (1, 5, 2)]
    elems = "".join(f"{k + 1} 2 2 0 0 {a} {b} {c}\n" for k, (a, b, c) in enumerate(tris))
    return (f"$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n{len(pts)}\n{nodes}$EndNodes\n"
            f"$Elements\n{len(tris)}\n{elems}$EndElements\n")


def geo_entries() -> list[Entry]:
    out = []
    solver = 'backend = "mfem"\nh = 0.25\nmesh_time_limit = 20.0'
    dom = 'shape = "file"\nfile = "d.geo"'
    for k, (pre, frag) in enumerate(GEO_BAD):
        code = 2
        out.append(check(f"geo {k} {pre.splitlines()[0][:24]}",
                         case(domain=dom, solver=solver), code, frag,
                         files={"d.geo": pre + GEO}, needs=("gmsh", "mfem")))
    good = [("lc = 0.1;\n" + GEO.replace("0}", "0, lc}"), "ok"),
            ("n = 3;\nFor i In {1:n}\n  x~{i} = i;\nEndFor\n" + GEO, "ok"),
            ("lc = 1e-9;\n" + GEO.replace("0}", "0, lc}"), "ok"),   # clamped sizes
            ('// SystemCall in a comment is harmless\n' + GEO, "ok"),
            ("Mesh.MeshSizeMax = 0.1;\nGeometry.Tolerance = 1e-8;\n" + GEO, "ok"),
            ("If (1 > 0)\n  a = 1;\nElse\n  a = 2;\nEndIf\n" + GEO, "ok")]
    for k, (text, frag) in enumerate(good):
        out.append(check(f"geo accepted {k}", case(domain=dom, solver=solver), 0, frag,
                         files={"d.geo": text}, needs=("gmsh", "mfem")))
    other = [("empty.geo", "// nothing\n", "defines no curves"),
             ("open.geo", GEO.replace("Line(3) = {3,1};\n", ""), "not a set of closed curves"),
             ("bin.geo", b"\x00\x01\x02" * 100, "is a binary file"),
             ("latin.geo", "// caf\xe9\n".encode("latin-1") + GEO.encode(), "is not UTF-8"),
             ("bad.geo", "Point(1) = {0,0,0};\nLine(1) = {1,2,};\n", "gmsh rejects the script"),
             ("junk.msh", "hello\nworld\n", "meshio cannot read the domain file"),
             ("empty.msh", "", "meshio cannot read the domain file"),
             ("bin.msh", bytes(range(256)) * 8, "meshio cannot read the domain file"),
             ("folder.msh", None, "is a folder, expected a mesh file"),
             ("two.msh", _two_squares(), "lies outside the outer boundary"),
             ("hole.msh", _two_squares(inner=True), "ok")]
    out.append(Entry("domain file with a degenerate triangle", {
        "case.toml": case(domain='shape = "file"\nfile = "flat.msh"', solver=solver),
        "flat.msh": _flat_triangle()}, ["run", "case.toml", "--no-cache"], 2,
        "has 1 degenerate triangle(s) (zero area; the first near (0.5, 0))",
        needs=("gmsh", "mfem")))
    for name, content, frag in other:
        out.append(check(f"domain file {name}", case(
            domain=f'shape = "file"\nfile = "{name}"', solver=solver), 0 if frag == "ok" else 2,
            frag, files={name: content}, needs=("gmsh", "mfem")))
    return out


# -- packings -------------------------------------------------------------------------------

ATOMS = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp ff pp\n0 4\n0 4\n"
         "-0.5 0.5\nITEM: ATOMS id type x y z radius\n{rows}")
PACKED = ('[packing]\nsource = "{source}"\n{keys}\n[fabric]\nestimator = "loop"\nM = 10.0\n'
          '[domain]\nshape = "packing"\n[output]\ndir = "out"\n')


def packing_entries() -> list[Entry]:
    out = []
    files = [
        (ATOMS.format(n=2, rows="1e30 1 1 1 0 0.5\n2 1 2 1 0 0.5\n"), "below 2^53"),
        (ATOMS.format(n=2, rows="1 1 1 1 0 0.5\n1 1 2 1 0 0.5\n"), "atom id 1 appears twice"),
        (ATOMS.format(n=2, rows="1 1 1 1 0 0.5\n2 1 abc 1 0 0.5\n"), "'abc'"),
        (ATOMS.format(n=0, rows=""), "has atoms"),
        (ATOMS.format(n=3, rows="1 1 1 1 0 0.5\n2 1 2 1 0 0.5\n"), "pack.atoms"),
        ("", "empty file"), (b"\x00" * 64, "pack.atoms"),
        (ATOMS.format(n=2, rows="1 1 1 1 0 -0.5\n2 1 2 1 0 0.5\n"), "pack.atoms"),
        (ATOMS.format(n=2, rows="1 1 1 1 0 nan\n2 1 2 1 0 0.5\n"), "pack.atoms"),
        (None, "is a folder, expected a packing file"),
    ]
    for k, (content, frag) in enumerate(files):
        out.append(check(f"atoms {k}", PACKED.format(source="lammps-dump",
                                                     keys='atoms = "pack.atoms"'), 2, frag,
                         files={"pack.atoms": content}))
    out.append(check("atoms missing", PACKED.format(source="lammps-dump",
                                                    keys='atoms = "nope.atoms"'),
                     2, "no such file"))
    out.append(check("atoms device", PACKED.format(source="lammps-dump",
                                                   keys='atoms = "/dev/null"'),
                     2, "not a regular file"))
    out.append(check("type_radius as documented", PACKED.format(
        source="lammps-dump", keys='atoms = "pack.atoms"\ntype_radius = {1 = 0.5}'),
        0, "ok (case 'case')", files={"pack.atoms": ATOMS.replace(" radius", "").format(
            n=2, rows="1 1 1 1 0\n2 1 2 1 0\n")}))
    synth = [("loop_size = 0.0", "[packing] loop_size"),
             ("loop_size = -1.0", "[packing] loop_size"), ("seed = -1", "[packing] seed"),
             ("lloyd = 100000000", "less than or equal to 200"), ("lloyd = -1", "lloyd"),
 ("stripes_period = 0.0", "stripes_period"),
             ("size = [100000.0, 100000.0]", "more than the 5e+06"),
             ("size = 100000000000", "more than the 5e+06"),
             ("size = [10.0, nan]", "[packing.size]"), ("seed = 1.5", "[packing] seed"),
             ("sizee = 10", "did you mean 'size'?"), ("mu = -1.0", "mu")]
    for t_, frag in synth:
        out.append(check(f"synthetic {t_}", PACKED.format(source="synthetic",
                                                          keys=f"size = [20.0, 20.0]\n{t_}"
                                                          if not t_.startswith("size")
                                                          else t_), 2, frag))
    out.append(Entry("synthetic stretch = -1.0 on run", {"case.toml": PACKED.format(
        source="synthetic", keys="size = [20.0, 20.0]\nstretch = -1.0")},
        ["run", "case.toml"], 2, "stretch"))   # checked when the packing is made
    out.append(check("unknown source", PACKED.format(source="lammps-dumpp", keys=""), 2,
                     "unknown packing source 'lammps-dumpp'"))
    out.append(check("source typo", PACKED.format(source="synthetic", keys="").replace(
        'source = "synthetic"', 'sourse = "synthetic"'), 2, "did you mean 'source'?"))
    return out


# -- outputs, environment -------------------------------------------------------------------

def output_entries() -> list[Entry]:
    text = case()
    old = json.dumps({"stressgeo": "0.1", "status": "ok"})
    return [
        Entry("out is a file", {"case.toml": text, "out": "x"}, ["run", "case.toml"], 2,
              "is a file, not a folder", keeps=("out",)),
        Entry("out has a foreign file", {"case.toml": text, "out/notes.txt": "mine"},
              ["run", "case.toml"], 2, "holds files that are not from a stressgeo run "
              "(notes.txt)", keeps=("out/notes.txt",)),
        Entry("old report without files", {"case.toml": text, "out/report.json": old,
                                           "out/my-notes.txt": "mine"},
              ["run", "case.toml"], 2, "(my-notes.txt)",
              keeps=("out/my-notes.txt", "out/report.json")),
        Entry("report.json is a folder", {"case.toml": text, "out/report.json": None},
              ["run", "case.toml"], 2, "report.json in it is not a file"),
        Entry("foreign report.json", {"case.toml": text, "out/report.json": "[1]"},
              ["run", "case.toml"], 2, "holds files that are not from a stressgeo run",
              keeps=("out/report.json",)),
        Entry("--out /proc", {"case.toml": text}, ["run", "case.toml", "--out",
                                                   "/proc/stressgeo-out"], 2,
              "cannot be created or replaced"),
        Entry("run ok", {"case.toml": text}, ["run", "case.toml"], 0, "verdict elliptic"),
    ]


ENV_VALUES = ["inf", "1e400", "-1", "abc", "nan", "", "1e10"]
ENV_NAMES = ["STRESSGEO_CACHE_MAX_MB", "STRESSGEO_FACTOR_CACHE_MB"]


def env_entries() -> list[Entry]:
    return [check(f"env {n}={v!r}", case(), 2, f"environment variable {n} = {v!r}",
                  env={n: v}) for n in ENV_NAMES for v in ENV_VALUES]


# -- sweeps ---------------------------------------------------------------------------------

def sweep_entries() -> list[Entry]:
    base = case()
    def sw(name, text, code, frag, files=None, argv=None, keeps=()):
        return Entry(f"sweep {name}", {"s.toml": text, "base.toml": base, **(files or {})},
                     argv or ["sweep", "--check", "s.toml"], code, frag, keeps=keeps)

    ax = '"solver.h" = [0.2, 0.25]'
    many = ", ".join(str(0.1 + k * 1e-6) for k in range(1000))
    return [
        sw("binary", bytes(range(256)), 2, "is a binary file"),
        sw("folder", None, 2, "is a folder"),
        sw("empty", "", 2, "is empty"),
        sw("utf16", "[sweep]\n".encode("utf-16"), 2, "UTF-16 encoded"),
        sw("not toml", "[sweep\n", 2, "not valid TOML"),
        sw("no sweep table", base, 2, "needs a [sweep] table"),
        sw("no axes", '[sweep]\nbase = "base.toml"\n', 2, "no axes"),
        sw("no base", f"[sweep]\n{ax}\n", 2, "no base case"),
        sw("base missing", f'[sweep]\nbase = "nope.toml"\n{ax}\n', 2, "no such case file"),
        sw("base folder", f'[sweep]\nbase = "dir"\n{ax}\n', 2, "is a folder",
           files={"dir": None}),
        sw("axis not a list", '[sweep]\nbase = "base.toml"\n"solver.h" = 0.2\n', 2,
           "expected a non-empty list"),
        sw("axis empty", '[sweep]\nbase = "base.toml"\n"solver.h" = []\n', 2,
           "expected a non-empty list"),
        sw("axis unknown", '[sweep]\nbase = "base.toml"\nperiod = [1, 2]\n', 2,
           "is neither a case key"),
        sw("axis into a value", '[sweep]\nbase = "base.toml"\n"solver.h.x" = [1, 2]\n', 2,
           "is not a table in the base case"),
        sw("zip lengths", '[sweep]\nbase = "base.toml"\nmode = "zip"\n"solver.h" = [0.2, 0.25]'
           '\n"verdict.grid_points" = [20]\n', 2, "needs axes of equal length"),
        sw("mode", f'[sweep]\nbase = "base.toml"\nmode = "all"\n{ax}\n', 2, "[sweep] mode"),
        sw("million cases", f'[sweep]\nbase = "base.toml"\n"solver.h" = [{many}]\n'
           f'"verdict.grid_points" = [{", ".join(str(8 + k) for k in range(1000))}]\n', 2,
           "the axes make 1,000,000 cases, more than the 10,000"),
        sw("workers million", f'[sweep]\nbase = "base.toml"\nworkers = 1000000\n{ax}\n', 2,
           "workers = 1000000 starts a process each"),
        sw("workers zero", f'[sweep]\nbase = "base.toml"\nworkers = 0\n{ax}\n', 2,
           "[sweep] workers"),
        sw("workers oversubscribed", f'[sweep]\nbase = "base.toml"\nworkers = 100000\n'
           f'oversubscribe = true\n{ax}\n', 2, "with oversubscribe"),
        sw("--workers million", f'[sweep]\nbase = "base.toml"\n{ax}\n', 2,
           "--workers = 1000000 starts a process each",
           argv=["sweep", "--check", "s.toml", "--workers", "1000000"]),
        sw("bad case value", '[sweep]\nbase = "base.toml"\n"solver.h" = [0.2, -1.0]\n', 2,
           "[solver] h"),
        sw("bad base case", '[sweep]\nbase = "base.toml"\n"solver.h" = [0.2]\n', 2,
           "[fabric] Fxx", files={"base.toml": case(fabric='Fxx = "log(x)"\nFyy = "1"')}),
        sw("repeated values", '[sweep]\nbase = "base.toml"\n"solver.h" = [0.2, 0.2]\n', 2,
           "would share the folder"),
        sw("name", f'[sweep]\nbase = "base.toml"\nname = "../x"\n{ax}\n', 2, "[sweep] name"),
        sw("spread", f'[sweep]\nbase = "base.toml"\nspread = "seed"\n{ax}\n', 2,
           "is not an axis"),
        sw("user results.csv", f'[sweep]\nbase = "base.toml"\nout = "res"\n{ax}\n', 2,
           "holds results.csv, which no sweep wrote there",
           files={"res/results.csv": "mine\n"}, keeps=("res/results.csv",)),
        sw("user index.html", f'[sweep]\nbase = "base.toml"\nout = "res"\n{ax}\n', 2,
           "holds index.html, which no sweep wrote there",
           files={"res/index.html": "<p>mine</p>"}, keeps=("res/index.html",)),
        sw("user index.html on run", f'[sweep]\nbase = "base.toml"\nout = "res"\n{ax}\n', 2,
           "holds index.html", files={"res/index.html": "<p>mine</p>"},
           argv=["sweep", "s.toml", "--workers", "1"], keeps=("res/index.html",)),
        sw("bad manifest", f'[sweep]\nbase = "base.toml"\nout = "res"\n{ax}\n', 2,
           "sweep.json in it is not a sweep's manifest", files={"res/sweep.json": "[]"}),
        sw("out is a file", f'[sweep]\nbase = "base.toml"\nout = "res"\n{ax}\n', 2,
           "is a file, not a folder", files={"res": "x"}),
        sw("check ok", f'[sweep]\nbase = "base.toml"\n{ax}\n', 0, "ok (2 cases"),
    ]


# -- the command line and stressgeo report --------------------------------------------------

def cli_entries() -> list[Entry]:
    two = {"one_line": False}
    return [
        Entry("unknown command", {}, ["rn", "x"], 2, "unknown command 'rn'"),
        Entry("run without case", {}, ["run"], 2, "the following arguments are required",
              **two),
        Entry("check two cases", {}, ["check", "a", "b"], 2, "unrecognized arguments", **two),
        Entry("run unknown option", {"case.toml": case()}, ["run", "case.toml", "--fast"], 2,
              "unrecognized arguments: --fast", **two),
        Entry("bench bad option", {}, ["bench", "--tols", "x"], 2, "unrecognized arguments",
              **two),
        Entry("bench bad value", {}, ["bench", "--orders", "x"], 2, "bench", **two),
        Entry("bench repeat 0", {}, ["bench", "--repeat", "0", "--out", "b"], 2,
              "bench --repeat 0: expected 1 to 1000"),
        Entry("bench no points", {}, ["bench", "--sizes", "-1", "--out", "b"], 2,
              "no benchmark point matches the options"),
        Entry("check missing file", {}, ["check", "nope.toml"], 2, "no such case file"),
        Entry("check folder", {"d": None}, ["check", "d"], 2, "is a folder"),
        Entry("check /dev/null", {}, ["check", "/dev/null"], 2, "is a device"),
        Entry("check binary", {"c.toml": bytes(range(256))}, ["check", "c.toml"], 2,
              "is a binary file"),
        Entry("check utf16", {"c.toml": case().encode("utf-16")}, ["check", "c.toml"], 2,
              "UTF-16 encoded"),
        Entry("check latin-1", {"c.toml": ("# caf\xe9\n" + case()).encode("latin-1")},
              ["check", "c.toml"], 2, "byte 0xe9 is not UTF-8"),
        Entry("check empty", {"c.toml": "  \n"}, ["check", "c.toml"], 2, "is empty"),
        Entry("check huge", {"c.toml": "#" * 1_100_000}, ["check", "c.toml"], 2,
              "a case file has at most"),
        Entry("report no folder", {}, ["report", "nope"], 2, "no such folder"),
        Entry("report empty", {"runs": None}, ["report", "runs"], 2, "no report.json"),
        Entry("report corrupt", {"runs/a/report.json": "{not json"}, ["report", "runs"], 2,
              "not a readable report.json"),
        Entry("report a list", {"runs/a/report.json": "[1, 2]"}, ["report", "runs"], 2,
              "not a stressgeo report.json"),
        Entry("report wrong sections", {"runs/a/report.json": json.dumps(
            {"stressgeo": "1", "errors": [1], "solver": "x"})}, ["report", "runs"], 2,
            "not a stressgeo report.json"),
        Entry("report binary", {"runs/a/report.json": b"\xff\xfe\x00"}, ["report", "runs"], 2,
              "not a readable report.json"),
    ]


# -- misbehaving plugins (patches applied by the test) --------------------------------------

def plugin_entries() -> list[Entry]:
    text = case()
    rows = [("backend-nan-residual", "backend 'fd' returned the residual nan"),
            ("backend-inf-residual", "backend 'fd' returned the residual inf"),
            ("backend-negative-residual", "backend 'fd' returned the residual -1.0"),
            ("backend-nan-stress", "backend 'fd' returned a stress at the quadrature points "
                                   "with a non-finite value"),
            ("backend-nan-psi", "backend 'fd' returned psi at the quadrature points"),
            ("backend-stress-shape", "backend 'fd' returned a stress at the quadrature points "
                                     "of shape"),
            ("backend-zero-dofs", "backend 'fd' returned 0 unknowns"),
            ("backend-not-a-solution", "backend 'fd' returned dict, not a Solution"),
            ("backend-exit-0", "backend 'fd' called sys.exit(0)"),
            ("backend-exit-3", "backend 'fd' called sys.exit(3)"),
            ("backend-raises", "in backend 'fd': a bug or an unsupported input"),
            ("estimator-asymmetric", "fabric estimator 'expression' returned an asymmetric "
                                     "fabric"),
            ("estimator-shape", "fabric estimator 'expression' returned a fabric F of shape"),
            ("estimator-exit", "fabric estimator 'expression' called sys.exit(0)"),
            ("estimator-not-a-field", "returned str, not a FabricField"),
            ("reporter-exit", "reporter 'json' called sys.exit(1)"),
            ]
    run = ["run", "case.toml", "--no-cache"]   # a patched plugin's results are not reused
    out = [Entry(f"plugin {p}", {"case.toml": text}, run, 1, frag, patch=p)
           for p, frag in rows]
    vtu = case().replace('formats = ["json"]', 'formats = ["json", "vtu"]')
    out.append(Entry("plugin reporter-partial", {"case.toml": vtu}, run, 1,
                     "stage 'report:vtu' failed: OSError: disk full", patch="reporter-partial"))
    out.append(Entry("interrupted solve", {"case.toml": text}, run, 130, "interrupted",
                     patch="interrupt"))
    hull = PACKED.format(source="synthetic", keys="size = [20.0, 20.0]").replace(
        'shape = "packing"', 'shape = "packing"\nregion = "hull"') + (
        '[loading]\nkind = "traction"\n[loading.top]\nty = 1.0\n[loading.bottom]\nty = -1.0\n'
        '[solver]\nbackend = "mfem"\nh = 2.0\n')
    out.append(Entry("hull traction on a missing part", {"case.toml": hull}, run, 2,
                     "unknown boundary part 'top'; the domain has parts edge0",
                     needs=("mfem", "gmsh")))
    # a NaN in a fabric is the fabric's (a formula's or a packing's), named as such
    out.append(Entry("plugin estimator-nan-lap", {"case.toml": text}, run, 2,
                     "the Laplacian of the fabric (ΔFxx) is NaN", patch="estimator-nan-lap"))
    synth = PACKED.format(source="synthetic", keys="size = [20.0, 20.0]")
    out += [Entry("plugin source-exit", {"case.toml": synth}, run, 1,
                  "packing source 'synthetic' called sys.exit(2)", patch="source-exit"),
            Entry("plugin source-coincident", {"case.toml": synth}, run, 2,
                  "have the same centre", patch="source-coincident"),
            Entry("plugin source-not-a-packing", {"case.toml": synth}, run, 1,
                  "returned list, not a Packing", patch="source-not-a-packing")]
    return out
