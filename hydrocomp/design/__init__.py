"""Design methods over component models.

- `transmission`: the steady state of a pump-line-motor circuit compiled from the component
  library, and brute-force sweeps of its motor displacement;
- `displacement`: the optimal motor displacement by IPOPT (thesis section 3, Table 3);
- `lookup`: the optimal-displacement table (CSV, CasADi look-up, `LookupTable2D` block);
- `robust`: uncertainty weights, H-infinity synthesis and mu analysis (extra ``robust``).

This layer uses the kernel and `hydrocomp.components`; the studies built on it live in
`hydrocomp.library`.
"""
