"""Hill and Coulomb cavity benchmarks on a series of meshes (docs/verification.md).

    python benchmarks/fem2d_plastic_series.py          # about 3 minutes with pypardiso
"""
import numpy as np, sys, time

import fem2d.verify as V
levels = [(12,24),(16,32),(20,40),(24,48),(32,64),(40,80),(48,96),(64,128)]
for nR, nth in levels:
    V._shell = lambda res, n=(nR, nth): n
    t=time.perf_counter()
    h = V.hill('x')[0]; c = V.coulomb('x')[0]
    print(nR, nth, h['dofs'], 'hill %.3e' % (h['value']/h['reference']-1), 'coulomb %.3e' % (c['value']/c['reference']-1), '%.0fs' % (time.perf_counter()-t), flush=True)
