* Component values of the ocellar chain: the one place they are written down until
* the KiCad schematic (hardware/ocellar_pcb) takes over. Python reads this file too
* (bioflight.analysis.values), so the analytic expectations use the same numbers.
* Plain positive SPICE numbers only (1.1k, 470n, 2.2meg); no expressions.
*
* Band-pass stage, table 3.1: Rs = Rb1, Cs = Cb1, Rf = Rb2, Cf = Cb2
.param RS=1.1k CS=1u RF=20k CF=0.47u
* Roll difference amplifier, table 3.1 Rc1..Rc4 = R1..R4 of (3.5)
.param RC1=1k RC2=1k RC3=1k RC4=1k
* Pitch: 4-diode board, a second difference amplifier R1..R4 (fig. 3.5)
.param RP1=1k RP2=1k RP3=1k RP4=1k
* Pitch: 3-diode circuit, the inverting amplifier of (3.7): Rc5 = R4 (in), Rc6 = R5 (feedback)
.param RC5=1k RC6=1k
* Mid-rail reference: divider RREF1 (to V+) / RREF2 (to GND), filter CREF, buffered
.param RREF1=100k RREF2=100k CREF=1u
* Common-mode (sum) channel on the spare amplifier: inverting summer, gain RCMF/RCMI per input
.param RCMI=10k RCMF=2.5k
* Supply
.param VSUP=5
