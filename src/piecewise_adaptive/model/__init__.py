"""The arm: ``Robot`` (from a URDF, an MJCF, a bundled name or a Pinocchio model), its parameter layout θ, payloads,
physical consistency, the energy regressors and the bundled arms."""
