"""Test bench of the ADXL335 model (for the accelerometer daughterboard): its datasheet
figures measured back from simulation.

Expectations are the datasheet's own numbers where it gives them (sensitivity at 3 V and
3.6 V, 0 g at VS/2, 32 kOhm, the 50 Hz of 0.1 uF, 350 uA) and the named parameters where
the figure is an assumption (noise, internal poles, full scale); the checks say which.
"""

import math

import numpy as np

from bioflight.analysis.devices.benches import ADXL_LIB, crossing, header, slope
from bioflight.analysis.tools.checks import absolute_check, relative_check
from bioflight.analysis.tools.libparams import subckt_params
from bioflight.analysis.tools.ngspice import Analysis, run_deck

__all__ = ["measure", "checks", "DATASHEET"]

#: Datasheet figures (components.md section 4a): V/g at VS = 3 V, 3.6 V and 2 V; ohm; Hz with
#: 0.1 uF; A at 3 V.
DATASHEET = {"sens_3v": 0.300, "sens_3v6": 0.360, "sens_2v": 0.195, "rout": 32e3, "f_0u1": 50.0, "idd_3v": 350e-6}
CX = 0.1e-6


def _deck(lib, vs, load=None):
    lines = [f"VS vs 0 DC {vs}", "VA ax 0 DC 0 AC 1", "VZ az 0 DC 0 AC 1",
             "X1 0 vs xo yo zo ax 0 az ADXL335", f"CX xo 0 {CX}", f"CY yo 0 {CX}", f"CZ zo 0 {CX}"]
    if load:
        lines.append(f"RL xo 0 {load}")
    return header(f"ADXL335 bench at {vs} V", lib) + "\n".join(lines)


def measure(lib=ADXL_LIB):
    """DC sweeps at 2, 3 and 3.6 V, the loaded output, AC with 0.1 uF, noise, supply current."""
    out = {}
    for vs in (2.0, 3.0, 3.6):
        dc, = run_deck(_deck(lib, vs), [Analysis("dc VA -6 6 0.05", ["v(xo)"])], name=f"adxl335_dc_{vs:g}")
        out[vs] = (dc["scale"], dc["v(xo)"])
    ac, nx, op = run_deck(_deck(lib, 3.0), [
        Analysis("ac dec 100 1 20k", ["v(xo)", "v(zo)"]),
        Analysis("noise v(xo) VA dec 10 0.5 2", ["onoise_spectrum"], plot="noise1"),
        Analysis("op", ["i(VS)", "v(xo)"]),
    ], name="adxl335_ac")
    nz, = run_deck(_deck(lib, 3.0), [Analysis("noise v(zo) VZ dec 10 0.5 2", ["onoise_spectrum"], plot="noise1")],
                   name="adxl335_noise_z")
    loaded, = run_deck(_deck(lib, 3.0, load="32k"), [Analysis("op", ["v(xo)"])], name="adxl335_load")
    out.update({"f": ac["frequency"], "Hx": ac["v(xo)"], "Hz": ac["v(zo)"], "noise_x": nx["onoise_spectrum"],
                "noise_z": nz["onoise_spectrum"], "idd": -op["i(vs)"][0], "v_open": op["v(xo)"][0],
                "v_loaded": loaded["v(xo)"][0]})
    return out


def _f3(f, h):
    db = 20 * np.log10(np.abs(h))
    return crossing(f, db, db[0] - 10 * math.log10(2))


def checks(data=None, lib=ADXL_LIB):
    data = data or measure(lib)
    p = subckt_params(lib, "ADXL335")
    stage = "ADXL335 model"
    g, v = data[3.0]
    sens = {vs: slope(data[vs][0][np.abs(data[vs][0]) <= 2.0], data[vs][1][np.abs(data[vs][0]) <= 2.0])
            for vs in (2.0, 3.0, 3.6)}
    zero = float(np.interp(0.0, g, v))
    rout = 32e3 * (data["v_open"] - data["v_loaded"]) / data["v_loaded"]
    f_rc = 1 / (2 * math.pi * p["ROUT"] * CX)
    fullscale = (v.max() - zero) / sens[3.0]
    sens_3 = sens[3.0]
    return [
        relative_check("adxl335.sensitivity_3v", "datasheet, 300 mV/g at 3 V", sens_3, DATASHEET["sens_3v"], 0.01,
                       "V/g", stage=stage),
        relative_check("adxl335.sensitivity_3v6", "datasheet, 360 mV/g at 3.6 V (ratiometric)", sens[3.6],
                       DATASHEET["sens_3v6"], 0.01, "V/g", stage=stage),
        relative_check("adxl335.sensitivity_2v", "datasheet, 195 mV/g at 2 V", sens[2.0], DATASHEET["sens_2v"], 0.04,
                       "V/g", stage=stage, note="the model is exactly ratiometric (200 mV/g); the part is 2.5 % "
                                                "below that at 2 V"),
        absolute_check("adxl335.zero_g_3v", "datasheet, 0 g at VS/2", zero, 1.5, 1e-3, "V", stage=stage),
        relative_check("adxl335.output_resistance", "datasheet, 32 kOhm", rout, DATASHEET["rout"], 0.01, "ohm",
                       stage=stage, note="from the output with and without 32 kOhm to COM"),
        relative_check("adxl335.bandwidth_0u1", "datasheet, 0.1 uF -> 50 Hz", _f3(data["f"], data["Hx"]),
                       DATASHEET["f_0u1"], 0.02, "Hz", stage=stage,
                       note=f"x with CX = 0.1 uF; the RC alone gives {f_rc:.1f} Hz, the internal pole lowers it"),
        relative_check("adxl335.noise_x", "assumed ENXY (150 ug/rtHz at 3 V)", float(np.median(data["noise_x"])),
                       p["ENXY"], 0.01, "V/rtHz", stage=stage,
                       note=f"{1e6 * float(np.median(data['noise_x'])) / sens_3:.0f} ug/rtHz at 300 mV/g"),
        relative_check("adxl335.noise_z", "assumed ENZ", float(np.median(data["noise_z"])), p["ENZ"], 0.01, "V/rtHz",
                       stage=stage),
        relative_check("adxl335.full_scale", "assumed FS (typical +-3.6 g)", fullscale, p["FS"], 0.01, "g",
                       stage=stage),
        relative_check("adxl335.supply_current", "datasheet, 350 uA at 3 V", data["idd"], DATASHEET["idd_3v"], 0.02,
                       "A", stage=stage),
    ]
