"""Control: the CBF-QP safety filter (eqs. 6–7, 40–41) solved with OSQP, with its fallback chain."""
