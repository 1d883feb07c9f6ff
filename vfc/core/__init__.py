"""The flight core: the laws and the plant written once (vfc.control, vfc.plant) and compiled by numba
(vfc.jit), and the tick and flight loops the three drivers run on them (the live vehicle, `vfc sim`,
the batch). Values cross into compiled code as float arrays laid out by the named indices of layout."""
