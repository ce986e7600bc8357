"""Studies on top of the map and the FMUs: read-outs, sweeps, bitstream spectra,
figures and the paper's demo.
"""
