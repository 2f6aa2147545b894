"""Flight dynamics and control (dissertation ch. 4): studies, checks and figures.

* ``sixdof`` -- the 6-DOF model and appendix A's forms two ways, the text's claims (``sixdof_plots``);
* ``roll`` -- the 1-DOF roll loop of ch. 4.2.2.1, its two routes and its checks;
* ``lateral`` -- the 2-DOF lateral model's eigenvalues;
* ``fafb`` -- force feedback and FAFB on it: tables 4.4/4.5, gain against delay, disturbance shapes;
* ``identify`` -- output-error identification of G_A and table 4.3 (``identify_plots``);
* ``spice_loops``, ``spice_fafb`` -- the plants, the law and FAFB in ngspice against python-control;
* ``plots`` -- the other figures.
"""
