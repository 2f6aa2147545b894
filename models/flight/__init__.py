"""Flight dynamics and control (dissertation ch. 4, appendix A): mathematics only.

* ``roll`` -- the 1-DOF roll loop of ch. 4.2.2.1: G_P (4.54), the attitude law (4.55)/(4.56),
  the identified actuator-aero model G_A (4.60), S_i (4.57) and T (4.58) built two ways.
"""
