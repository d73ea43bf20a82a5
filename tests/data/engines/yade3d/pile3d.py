# A 3D YADE pile of 200 spheres settled in a box of facets; exported as YADE writes spheres:
# export.text (#format x_y_z_r) and SpherePack.save (plain x y z r lines).
# ruff: noqa: F821 - yade runs this with its own names (O, geom, the engines) predefined
from yade import export, pack

O.bodies.append(geom.facetBox((0.5, 0.5, 0.5), (0.5, 0.5, 0.5), wallMask=31))
sp = pack.SpherePack()
sp.makeCloud((0, 0, 0), (1, 1, 2), rMean=0.06, rRelFuzz=0.3, num=200, seed=1)
sp.toSimulation()
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Facet_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Facet_Sphere_ScGeom()],
                    [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(gravity=(0, 0, -9.81), damping=0.4),
]
O.dt = 0.5 * PWaveTimeStep()
O.run(15000, True)
export.text("pile3d.spheres")
out = pack.SpherePack()
out.fromSimulation()
out.save("pile3d.xyzr")
