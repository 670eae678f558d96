"""The arm and its world: the MJCF plant, its contact in N/m, the closed-form arm, the nominal model."""
