"""Calibration of an accelerometer array from a recording (ch. 3.3), and the subset study (3.17)/(3.18).

* ``body_states`` -- body-frame states from motion-capture poses: zero-phase smoothing,
  central differences, gravity in the body;
* ``excitation`` -- which states a recording leaves unexcited;
* ``linear`` -- the linear phase (3.8)-(3.16), with gravity;
* ``output_error`` -- the output-error refinement of every axis' seven parameters, with
  standard deviations corrected for coloured residuals;
* ``subsets`` -- sigma_e over random subsets of the calibrated axes and the fit of (3.18).
"""
