"""The accelerometer array's jobs (dissertation ch. 2.2, 3.3, 3.4): reading and writing
recordings (``recording``), the calibration command (``calibrate``), the studies of
figs. 2.10/2.11, the Cramer-Rao check and the subset study (``studies``), their check
records (``checks``) and figures (``plots``). The mathematics is ``bioflight.models.accel``."""
