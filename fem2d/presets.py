"""fem2d's mesh presets, in a module of their own so that the command line can name them
without importing the solver.

Each preset gives the lines reaching the surface (n_up), the lines below (n_down) and the
growth of the layers outwards from square cells at the cavity; each preset halves every element
of the last (the growth ratio is the square root of the last's), and the number of layers
follows from the domain."""

__all__ = ["PRESETS"]

PRESETS = {
    "coarse": dict(n_up=24, n_down=8, growth=1.44),
    "medium": dict(n_up=48, n_down=16, growth=1.2),
    "fine": dict(n_up=96, n_down=32, growth=1.2 ** 0.5),
}
