"""Issue 15: the consistent variant beside the paper variant on the shipped scenes (R+, breakdown
time, steps, wall time, the smallest step of the plastic work, the frictionless R+), then the
energy budget of sand-404 against the step. python scripts/consistent_check.py"""
import sys
import radial,time
import numpy as np
for s in ['sand-404','sand-230','schooner','sedan']:
  sc=radial.load_scene(s)
  out=[]
  for v in ['paper','consistent']:
    x=sc.replace(**{'model.variant':v})
    r=radial.solve(x,200); t=time.perf_counter()
    for i in range(3): r=radial.solve(x,200)
    w=(time.perf_counter()-t)/3
    h=radial.solve(x,200,history=True).history
    d=np.diff(h['plastic_dissipation'])
    out.append(f"{v}: {r.outcome} R+ {r.crater_radius:.4g} tb {r.breakdown_time:.4g} steps {r.steps} {w*1e3:.1f} ms min dD {d.min():.2e}")
    for kk in (0.0,):
      r0=radial.solve(x.replace(**{'medium.friction':0.0,'medium.cohesion':0.0}),200)
      out.append(f"   frictionless R+ {r0.crater_radius:.4g}")
  print(s, *out, sep='\n  ')
import radial,sys
sc=radial.load_scene("sand-404").replace(**{'model.variant':'consistent'})
def err(r):
    h=r.history; lhs=h['gas_work']-h['ambient_work']; ke=h['field_kinetic_energy']
    rhs=ke-ke[0]+h['gravity_energy']+h['shear_elastic_energy']+h['plastic_dissipation']
    import numpy as np
    return np.max(np.abs(lhs-rhs))/np.max(np.abs(lhs))
for cells in (100,200):
  for cfl,mo in [(0.75,0.003),(0.3,0.001),(0.1,0.0003)]:
    r=radial.solve(sc,cells,history=True,cfl=cfl,motion=mo)
    print(cells,cfl,mo,r.outcome,round(r.crater_radius,4),r.breakdown_time,r.steps,'energy err',err(r))
