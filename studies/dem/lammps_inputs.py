# ruff: noqa: E501  (LAMMPS input lines are kept whole)
"""LAMMPS input decks of the DEM ensemble: frictional polydisperse disks in 2D.

Each function returns the text of one LAMMPS input; ``make_packings.py`` writes it next to
the files it produces and runs ``lmp`` on it in that folder. A deck is deterministic for a
given seed on one process (LAMMPS' own random streams, seeded from the packing seed).

Material (every kind): ``units lj``, ``atom_style sphere``, ``dimension 2``, disk diameters
uniform in [0.7, 1.3] (polydisperse: no crystallisation), areal density 1, no gravity;
``pair_style granular`` with a hooke normal force (kn = 1e4, mass-velocity damping 50) and a
linear_history tangential force (kt = 5e3, damping 0.5, friction mu); the walls have the same
law. A viscous drag damps the motion (it does no work on a static state). Every state ends
with a damped relaxation at a fixed box and fixed walls until the largest net force on a grain
is below ``ftol`` times the mean contact force (``fix halt``), and is then dumped:

* ``<state>.atoms``: ``id type x y radius`` (``write_dump``, sorted by id);
* ``<state>.contacts``: a local dump of the touching pairs (``compute property/local patom1
  patom2 cutoff radius``, ``compute pair/local fx fy p1 p2 cutoff radius``), columns ``id1 id2
  fnx fny ftx fty``: the normal and the tangential force on atom id1 from atom id2;
* ``<state>.walls`` (walled kinds): a per-atom dump ``id f_wbot[*] f_wtop[*]`` of the two plane
  walls' ``contacts`` arrays (flag, force of the wall on the atom, contact point, radius) of the
  atoms touching a wall, then ``f_wplat[*]`` of the platen's block in the ``platen`` state;
* ``<load>.load`` (loaded states of the force loads): ``id fx fy``, the extra force applied to
  each loaded grain; the ``platen`` load instead adds its block's wall fix to ``.walls``;
* a line ``STATE <state> <THERMO numbers>`` in the log, which the driver parses.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import pi

#: the numbers of a deck's ``STATE`` log line, in order
THERMO = ("step", "ke", "fmax", "fmean", "fres", "pxx", "pyy", "pxy", "lx", "ly", "ytop",
          "wall_top_fx", "wall_top_fy", "wall_bot_fy")


@dataclass(frozen=True)
class Material:
    """Contact law and run controls shared by every deck."""

    mu: float = 0.5
    kn: float = 1.0e4
    kt: float = 5.0e3
    damp_n: float = 50.0
    damp_t: float = 0.5
    drag: float = 1.0
    dt: float = 1.0e-3
    dmin: float = 0.7
    dmax: float = 1.3
    ftol: float = 1.0e-6
    relax_steps: int = 400000

    @property
    def law(self) -> str:
        return (f"hooke {self.kn:g} {self.damp_n:g} tangential linear_history {self.kt:g} "
                f"{self.damp_t:g} {self.mu:g} damping mass_velocity")

    @property
    def mean_d2(self) -> float:
        """E[d^2] of the uniform diameter distribution on [dmin, dmax]."""
        return (self.dmax**3 - self.dmin**3) / (3 * (self.dmax - self.dmin))


def _setup(mat: Material) -> str:
    """Everything a deck needs once its atoms exist."""
    return f"""pair_style      granular
pair_coeff      * * {mat.law}
neighbor        0.3 bin
neigh_modify    delay 0 every 1 check yes
fix             integrate all nve/sphere disc
fix             flat all enforce2d
fix             drag all viscous {mat.drag:g}
timestep        {mat.dt:g}
compute         cf all pair/local force cutoff radius
compute         fmean all reduce ave c_cf inputs local
variable        fa atom sqrt(fx^2+fy^2)
compute         fmax all reduce max v_fa
variable        fres equal c_fmax/(c_fmean+1e-300)
"""


def _head(boundary: str) -> str:
    return f"""units           lj
dimension       2
atom_style      sphere
boundary        {boundary}
newton          off
comm_modify     vel yes
atom_modify     map array
"""


def _grains(n: int, seed: int, mat: Material, region: str) -> str:
    return f"""create_atoms    1 random {n} {seed} {region} overlap {mat.dmax:g} maxtry 10000
variable        dia atom {mat.dmin:g}+{mat.dmax - mat.dmin:g}*random(0,1,{seed + 17})
set             group all diameter v_dia
set             group all density/disc 1.0
velocity        all create 0.01 {seed + 29} loop geom
"""


def _walls(mat: Material, ytop: float) -> str:
    """A fixed plane floor at y = 0 and a plane top wall displaced by the variables dx, dy."""
    return f"""variable        dx equal 0.0
variable        dy equal 0.0
variable        ytop equal {ytop:.12g}+v_dy
fix             wbot all wall/gran granular {mat.law} yplane 0.0 NULL contacts
region          top plane 0 {ytop:.12g} 0 0 -1 0 side in move v_dx v_dy NULL units box
fix             wtop all wall/gran/region granular {mat.law} region top contacts
compute         wt all reduce sum f_wtop[2] f_wtop[3]
compute         wb all reduce sum f_wbot[3]
"""


def _relax_and_dump(state: str, mat: Material, walls: bool, extra: tuple[str, ...] = ()
                    ) -> str:
    """Relax at fixed walls and dump ``state``; ``extra`` names further wall fixes (with
    ``contacts``) whose arrays go into the ``.walls`` dump after the floor and the top wall."""
    cols = "step ke c_fmax c_fmean v_fres pxx pyy pxy lx ly"
    cols += " v_ytop c_wt[1] c_wt[2] c_wb" if walls else ""
    vals = " ".join(f"$({c}:%.12g)" for c in cols.split()) + ("" if walls else " $(ly) 0 0 0")
    wall_dump = ""
    if walls:
        fixes = ("wbot", "wtop", *extra)
        wall_dump = f"""variable        touch atom {"+".join(f"f_{w}[1]" for w in fixes)}
dump            walls all custom 1 {state}.walls id {" ".join(f"f_{w}[*]" for w in fixes)}
dump_modify     walls thresh v_touch > 0 format float %.10g sort id
"""
    return f"""# damped relaxation, box and walls fixed, until max |net force| < ftol x mean |f|
thermo_style    custom {cols}
thermo_modify   norm no
thermo          10000
fix             stop all halt 1000 v_fres < {mat.ftol:g} error continue
run             {mat.relax_steps}
unfix           stop
print           "STATE {state} {vals}"
write_dump      all custom {state}.atoms id type x y radius modify format float %.10g sort id
compute         ids all property/local patom1 patom2 cutoff radius
compute         frc all pair/local fx fy p1 p2 cutoff radius
dump            contacts all local 1 {state}.contacts c_ids[1] c_ids[2] &
                c_frc[1] c_frc[2] c_frc[3] c_frc[4]
dump_modify     contacts format float %.9g colname 1 id1 colname 2 id2 &
                colname 3 fnx colname 4 fny colname 5 ftx colname 6 fty
{wall_dump}run             0
undump          contacts
{"undump          walls" if walls else ""}
uncompute       ids
uncompute       frc
"""


def periodic(n: int, seed: int, pressure: float, strain_y: float, mat: Material) -> str:
    """Periodic box: a gas (area fraction 0.25) squeezed to 0.75, isotropic pressure control to
    ``pressure`` (press/berendsen, couple xy); with ``strain_y`` > 0 the box is then shortened
    in y by that engineering strain at a constant lateral pressure (biaxial compression,
    anisotropic fabric); relaxed at a fixed box and dumped as ``base``."""
    p = f"{pressure:g}"
    biax = ""
    if strain_y > 0:
        biax = f"""# biaxial compression: y shortened at the engineering rate 1e-3, x at pressure {p}
fix             baro all press/berendsen x {p} {p} 1.0 modulus 200.0 dilate all
fix             squeeze all deform 1 y erate -1.0e-3 remap x
run             {round(strain_y / 1e-3 / mat.dt)}
unfix           squeeze
unfix           baro
"""
    return _periodic_compressed(n, seed, pressure, mat) + biax + _relax_and_dump("base", mat,
                                                                                 walls=False)


def _periodic_compressed(n: int, seed: int, pressure: float, mat: Material) -> str:
    """A periodic box of ``n`` disks: a gas (area fraction 0.25) squeezed to 0.75, then at the
    isotropic pressure ``pressure`` (press/berendsen, couple xy)."""
    area = pi / 4 * n * mat.mean_d2
    l0, l1 = (area / 0.25) ** 0.5, (area / 0.75) ** 0.5
    p = f"{pressure:g}"
    return (_head("p p p") + f"""region          box block 0 {l0:.12g} 0 {l0:.12g} -0.5 0.5 units box
create_box      1 box
""" + _grains(n, seed, mat, "NULL") + _setup(mat) + f"""thermo_style    custom step ke press pxx pyy lx ly c_fmax
thermo          10000
fix             squeeze all deform 1 x final 0 {l1:.12g} y final 0 {l1:.12g} remap x
run             20000
unfix           squeeze
fix             baro all press/berendsen x {p} {p} 1.0 y {p} {p} 1.0 couple xy modulus 200.0 dilate all
run             60000
unfix           baro
""")


def periodic_shear(n: int, seed: int, pressure: float, shear: float, mat: Material) -> str:
    """As ``periodic`` up to the isotropic state, then simple shear of the periodic cell: the
    box turned triclinic and its tilt xy raised at the engineering shear rate 1e-3 until xy =
    ``shear`` times the initial y length, with y at the pressure ``pressure`` and x fixed
    (``fix deform/pressure``: ``xy erate`` and a proportional pressure controller on y;
    press/berendsen refuses a triclinic box); then the tilt is held while the controller
    keeps y at the pressure 20 000 steps (the stress of the moving packing is partly dynamic:
    without this the relaxation at a fixed box lost 20 % of the pressure); relaxed at the
    fixed tilted box and dumped as ``base``. The grains are remapped affinely (``remap x``): with ``remap v`` they carry the
    shear's velocity profile, which meets images at rest when the shear stops (2000 disks:
    the relaxation then lost 60 % of the pressure)."""
    p = f"{pressure:g}"
    rate, settle = 1.0e-3, 20000
    return _periodic_compressed(n, seed, pressure, mat) + f"""# simple shear: tilt xy at the engineering rate {rate:g} to {shear:g} of ly, y at pressure {p}
change_box      all triclinic
thermo_style    custom step ke press pxx pyy pxy lx ly xy c_fmax
fix             shear all deform/pressure 1 xy erate {rate:g} y pressure {p} 0.01 normalize/pressure yes max/rate {rate:g} remap x
run             {round(shear / rate / mat.dt)}
unfix           shear
# the tilt held, y at the pressure {p} while the shear's dynamic stress decays
fix             settle all deform/pressure 1 y pressure {p} 0.01 normalize/pressure yes max/rate {rate:g} remap x
run             {settle}
unfix           settle
""" + _relax_and_dump("base", mat, walls=False)


def _compress(pressure: float, rate: float, nmax: int, settle: int, mat: Material,
              tag: str) -> str:
    """Compress the box and the top wall at ``rate`` until the top wall carries ``pressure``;
    the stress of a moving wall is partly dynamic, so after each stop the walls rest
    ``settle`` steps, and the compression goes on while the static wall pressure is below 0.9
    of the target (at most 40 times)."""
    return f"""variable        iter_{tag} loop 40
label           more_{tag}
fix             squeeze all deform 1 x erate -{rate:g} y final 0 $(yhi*{1 - rate * nmax * mat.dt:.12g}:%.12g) remap x
fix             reach all halt 100 v_pwall > {pressure:g} error continue
run             {nmax}
unfix           reach
unfix           squeeze
run             {settle}
variable        pnow equal $(v_pwall:%.12g)
if              "${{pnow}} > {0.9 * pressure:g}" then "jump SELF done_{tag}"
next            iter_{tag}
jump            SELF more_{tag}
label           done_{tag}
"""


def walled(n: int, seed: int, pressure: float, shear: float, mat: Material,
           load_text: str = "") -> str:
    """Periodic in x between a fixed floor (y = 0) and a plane top wall: a gas at area fraction
    0.25 squeezed at one engineering strain rate in x (the box) and y (the top wall) to 0.70,
    left to come to rest, then compressed ten times slower until the top wall carries
    ``pressure`` per unit length at rest (0.9 of it at least),
    relaxed and dumped as ``base``; with ``shear`` > 0 the top wall is first moved along x by
    ``shear`` times the height (simple shear at constant height, anisotropic fabric). Then
    ``load_text`` (``loads``) runs on the base state."""
    area = pi / 4 * n * mat.mean_d2
    l0 = (area / 0.25) ** 0.5
    fast, slow = 1.0e-2, 1.0e-3
    strain1 = 1 - (0.25 / 0.70) ** 0.5
    nmax, settle = 200000, 5000
    sh = ""
    if shear > 0:
        sh = f"""# simple shear: the top wall moves along x by {shear:g} x its height, at fixed height
variable        h0 equal $(v_ytop:%.12g)
variable        s2 equal $(step)
variable        dx equal {2 * slow:g}*v_h0*(step-v_s2)*dt
run             {round(shear / (2 * slow) / mat.dt)}
variable        dxf equal $(v_dx:%.12g)
variable        dx equal ${{dxf}}
# the loose packing contracts under shear at a fixed height and loses its pressure
# (liquefaction): it is compressed again, with the top wall at its new x, to the pressure
variable        dy equal yhi-{l0:.12g}
""" + _compress(pressure, slow, nmax, settle, mat, "c2") + """variable        dyf equal $(v_dy:%.12g)
variable        dy equal ${dyf}
"""
    h1 = l0 * (0.25 / 0.70) ** 0.5
    return (_head("p f p") + f"""region          box block 0 {l0:.12g} 0 {l0:.12g} -0.5 0.5 units box
create_box      1 box
region          gas block EDGE EDGE 0.7 {l0 - 0.7:.12g} -0.5 0.5 units box
""" + _grains(n, seed, mat, "gas") + _setup(mat) + _walls(mat, l0) + f"""
# squeeze: the box (atoms remapped affinely towards the floor) with the top wall at its top, at
# one engineering rate in x and y, to area fraction 0.70; then left to come to rest
variable        pwall equal -c_wt[2]/lx
thermo_style    custom step ke pxx pyy lx v_ytop v_pwall c_fmax
thermo          10000
variable        dy equal yhi-{l0:.12g}
fix             squeeze all deform 1 x final 0 {h1:.12g} y final 0 {h1:.12g} remap x
run             {round(strain1 / fast / mat.dt)}
unfix           squeeze
run             {settle}
# compression ten times slower until the top wall carries the pressure at rest
""" + _compress(pressure, slow, nmax, settle, mat, "c1") + """variable        dyf equal $(v_dy:%.12g)
variable        dy equal ${dyf}
""" + sh + _relax_and_dump("base", mat, walls=True) + load_text)


#: the loads applied to a walled base state: extra forces on the grains under the top wall,
#: and a rigid platen with a stepped profile (``platen``)
LOADS = ("point", "patch", "traction", "wave", "platen")
#: width of the platen's step, a fraction of the box width
PLATEN_WIDTH = 0.2


def loads(names: list[str], amplitudes: dict[str, float], mat: Material) -> str:
    """Deck lines that follow a walled base state: each load in turn is applied to the grains
    that touch the top wall, relaxed at fixed walls and dumped as ``<load>``, then removed and
    relaxed again, dumped as ``rest-<load>`` (the reference state of the next load; the
    contacts keep their tangential history throughout):

    * ``point``: the amplitude downwards on the one top grain nearest the middle of the box;
    * ``patch``: the amplitude downwards shared equally by the top grains with |x - x_c| < 2;
    * ``traction``: the amplitude along +x shared equally by the same patch of grains;
    * ``wave``: a vertical force ``amplitude cos(2 pi (x - x_c) / L)`` on every top grain;
    * ``platen``: a rigid step pushed ``amplitude`` down through the top wall (``platen``).

    A fragile packing can relax away from the fixed top wall once a load is removed; a later
    force load then has no grain to act on, and the run stops there with a line ``NOLOAD
    <load> ...`` (the driver records that load and the ones after it as not made)."""
    out = ["variable        xc equal (xlo+xhi)/2\n"]
    for k, load in enumerate(names):
        if load not in LOADS:
            raise ValueError(f"unknown load {load!r}, expected one of {', '.join(LOADS)}")
        if load == "platen":
            out.append(platen(amplitudes[load], mat, rest=k < len(names) - 1))
            continue
        a = f"{amplitudes[load]:.12g}"
        pick = {
            "point": "variable        dist atom (abs(x-v_xc)+1e3*(1-f_wtop[1]))\n"
                     "compute         dmin all reduce min v_dist\n"
                     "run             0\n"
                     "variable        pick atom v_dist<$(c_dmin:%.12g)+1e-6\n"
                     "uncompute       dmin\n",
            "patch": "variable        pick atom f_wtop[1]>0&&abs(x-v_xc)<2.0\n",
            "traction": "variable        pick atom f_wtop[1]>0&&abs(x-v_xc)<2.0\n",
            "wave": "variable        pick atom f_wtop[1]>0\n",
        }[load]
        fx, fy = {
            "point": ("0.0", f"-{a}/v_np"),
            "patch": ("0.0", f"-{a}/v_np"),
            "traction": (f"{a}/v_np", "0.0"),
            "wave": ("0.0", f"-{a}*cos(2*PI*(x-v_xc)/lx)"),
        }[load]
        style = "atom" if load == "wave" else "equal"
        out.append(f"""# load {load}
{pick}group           loaded variable pick
variable        np equal $(count(loaded))
if "${{np}} == 0" then "print 'NOLOAD {load} no grain touches the top wall'" "quit 0"
variable        lfx {style} {fx}
variable        lfy {style} {fy}
fix             load loaded addforce v_lfx v_lfy 0.0
variable        dfx atom v_lfx
variable        dfy atom v_lfy
""" + _relax_and_dump(load, mat, walls=True) + f"""# the applied forces at rest (wave: at the grains' final positions)
dump            load loaded custom 1 {load}.load id v_dfx v_dfy
dump_modify     load format float %.12g sort id colname 2 fx colname 3 fy
run             0
undump          load
unfix           load
group           loaded delete
"""
            + "variable        pick delete\nvariable        lfx delete\nvariable        lfy delete\n"
            + "variable        dfx delete\nvariable        dfy delete\n"
            + (_relax_and_dump(f"rest-{load}", mat, walls=True) if k < len(names) - 1 else ""))
    return "".join(out)


def platen(depth: float, mat: Material, rest: bool) -> str:
    """Deck lines of the ``platen`` load: the top wall becomes a rigid platen with a stepped
    profile. A rigid block of width ``PLATEN_WIDTH`` times the box width, centred on the box,
    its bottom face flush with the top wall, is pushed down through the fixed top wall into the
    packing by ``depth`` at 1e-6 per step (region ``plat``, its own ``fix wall/gran/region``
    ``wplat`` with the walls' law and ``contacts``) and held there: a step of that depth in
    the platen's face (displacement control: the DEM decides the force). The state is relaxed
    with the platen fixed and dumped as ``platen`` (its ``.walls`` carry ``f_wplat[*]`` after
    the floor and the top wall); a log line ``PLATEN depth width force_x force_y`` gives the
    step and the platen's force on the grains. The depth should exceed the grains' overlaps
    with the wall, so that the grains under the step leave the plane wall. With ``rest`` the
    block is removed and the packing relaxed again (``rest-platen``)."""
    steps = round(depth / 1.0e-6)
    return f"""# load platen: a rigid step of width {PLATEN_WIDTH:g} lx pushed {depth:g} through the top wall
variable        pd equal 0.0
variable        pw equal $({PLATEN_WIDTH:g}*lx:%.12g)
region          plat block $(v_xc-0.5*v_pw:%.12g) $(v_xc+0.5*v_pw:%.12g) $(v_ytop:%.12g) INF INF INF side out move NULL v_pd NULL units box
fix             wplat all wall/gran/region granular {mat.law} region plat contacts
compute         wp all reduce sum f_wplat[2] f_wplat[3]
variable        s0 equal $(step)
variable        pd equal -{depth / steps:.12g}*(step-v_s0)
run             {steps}
variable        pd equal -{depth:.12g}
""" + _relax_and_dump("platen", mat, walls=True, extra=("wplat",)) + """print           "PLATEN $(-v_pd:%.12g) $(v_pw:%.12g) $(c_wp[1]:%.12g) $(c_wp[2]:%.12g)"
""" + ("" if not rest else """unfix           wplat
uncompute       wp
region          plat delete
""" + _relax_and_dump("rest-platen", mat, walls=True))
