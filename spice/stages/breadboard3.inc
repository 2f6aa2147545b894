* Values of the 3-photodiode breadboard of fig. 3.1 that the 4-photodiode board does
* not have: the inverting pitch amplifier of (3.7), table 3.1 Rc5 = R4 (input) and
* Rc6 = R5 (feedback). Every other value comes from the KiCad schematic.
.param RC5=1k RC6=1k
