"""fem2d's mesh presets, in a module of their own so that the command line can name them
without importing the solver.

Each preset gives the lines reaching the surface (n_up), the lines below (n_down) and the
growth of the layers outwards from square cells at the cavity; each preset halves every element
of the last (the growth ratio is the square root of the last's), and the number of layers
follows from the domain.

reuse_rate: the modified Newton's test for a fresh factorisation (fem2d.stepper.Setup.reuse_rate:
the factorised tangent is kept while the residual falls by this factor an iteration). A
factorisation costs more against a residual the finer the mesh (SuperLU's fill), so medium
keeps it longer: Schooner medium 0.58 of the time at 0.85 against 0.5, R+ within the solver-path
spread; coarse gains nothing measurable (docs/performance.md, "Keeping the factorisation longer
on the medium mesh"). fine was not measured and keeps 0.5."""

__all__ = ["PRESETS", "MESH_METHODS"]

#: How the mesh lines run (fem2d.mesh's constructions; fem2d.solve's mesh): "conformal", bent to
#: meet the ground at right angles (the default), or "rays", the straight rays from the charge.
MESH_METHODS = ("conformal", "rays")

PRESETS = {
    "coarse": dict(n_up=24, n_down=8, growth=1.44, reuse_rate=0.5),
    "medium": dict(n_up=48, n_down=16, growth=1.2, reuse_rate=0.85),
    "fine": dict(n_up=96, n_down=32, growth=1.2 ** 0.5, reuse_rate=0.5),
}
