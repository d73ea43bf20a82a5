# A 2D YADE pile: 150 spheres with their centres in the plane z = 0 (blockedDOFs "zXY"),
# settled under gravity -y between the walls x = 0, x = 1 and the floor y = 0. Exported with
# the recipe of the importers' documentation: export.textExt(..., "id_x_y_z_r_matId") and one
# line per real interaction, the force on body id1 and the contact point.
# ruff: noqa: F821 - yade runs this with its own names (O, utils, the engines) predefined
import random

from yade import export

random.seed(1)
for w in (utils.wall(0, axis=0), utils.wall(1, axis=0), utils.wall(0, axis=1)):
    O.bodies.append(w)
for _ in range(150):
    r = 0.03 * (1 + 0.3 * (random.random() - 0.5))
    b = sphere((0.05 + 0.9 * random.random(), 0.05 + 1.5 * random.random(), 0), r)
    b.state.blockedDOFs = "zXY"
    O.bodies.append(b)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(gravity=(0, -9.81, 0), damping=0.4),
]
O.dt = 0.5 * PWaveTimeStep()
O.run(20000, True)
export.textExt("pile2d.spheres", format="id_x_y_z_r_matId")
with open("pile2d.interactions", "w") as f:
    f.write("# id1 id2 fx fy fz cx cy cz\n")
    for i in O.interactions:
        if not i.isReal:
            continue
        F, c = -(i.phys.normalForce + i.phys.shearForce), i.geom.contactPoint
        f.write(f"{i.id1} {i.id2} {F[0]:.9g} {F[1]:.9g} {F[2]:.9g} "
                f"{c[0]:.9g} {c[1]:.9g} {c[2]:.9g}\n")
