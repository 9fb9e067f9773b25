"""The paper's published values (placeholder until the full module lands)."""
import numpy as np

#: σ11/σ22 of the paper's seven biaxial loads (section 7; σ12 = 0, σ11 + σ22 = 2).
BIAXIAL_RATIOS = (0.361, 0.5, 2.0 / 3.0, 1.0, float(np.sqrt(3.0)), 3.0, 10.0)
