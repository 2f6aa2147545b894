"""The distributed accelerometer array (dissertation ch. 2.2, 3.3, 3.4): mathematics only.

* ``kinematics`` -- the acceleration of a point of a rigid body (2.35)-(2.42), the state
  vector (2.30) and the calibration regressors (3.9), with gravity (specific force);
* ``rotation`` -- unit quaternions (scalar first) and rotation matrices;
* ``array`` -- uniaxial readings (2.43)/(2.44) and the measurement matrix C (2.45)-(2.49);
* ``inertia`` -- E(m, I) (2.31) and the inertia tensor of (2.32)/(2.33);
* ``estimator`` -- the least-squares estimate (2.50), force and torque (2.51), the
  Cramer-Rao bound, observability and geometry figures;
* ``simulation`` -- the study of figs. 2.9-2.11 (2.52)-(2.55);
* ``trajectory`` -- analytic 6-DOF motions, for simulated recordings with known truth;
* ``calibration`` -- body states from poses, the linear phase (3.8)-(3.16) and the
  output-error refinement, the subset study (3.17)/(3.18).

No I/O, no plotting: reading recordings and writing results is ``bioflight.analysis.accel``.
"""
