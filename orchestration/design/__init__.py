"""Robust design: centric plant and uncertainty-weight fits, synthesis, reduction, NP/RS/RP."""
