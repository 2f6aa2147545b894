"""Flight dynamics and control (dissertation ch. 4, appendix A): mathematics only.

* ``sixdof`` -- the generic 6-DOF model (4.10)-(4.15), table 4.2, FAFB and the shaping filters,
  appendix A's forms and the interconnected blocks;
* ``roll`` -- the 1-DOF roll loop of ch. 4.2.2.1: G_P (4.54), the attitude law (4.55)/(4.56),
  the identified actuator-aero model G_A (4.60), S_i (4.57) and T (4.58) built two ways;
* ``lateral`` -- the 2-DOF lateral reduced-order model (4.61)-(4.63), table 4.3;
* ``fafb`` -- static force feedback (4.34) and force-adaptive feedback (4.40)/(4.41) on it, the
  algebraic inner loop solved.
"""
