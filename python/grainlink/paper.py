"""What Delenne, El Youssoufi & Bénet (2002) report of their validation
(Figs. 7–9), as the reproduction's report quotes it beside our results.
Shared by ``reproduce`` (which runs the cases) and ``report`` (which writes
the report), so that neither imports the other for it."""

PAPER = {
    "curve": "Fig. 7: the simulated force–displacement curve of the defect-free sample has the shape "
    "and the stiffness of the experimental ones; the simulation underestimates the rupture "
    "threshold, which the authors blame on the brittle simplification of the bond law "
    "(the measured laws are ductile past the peak).",
    "core": "Fig. 8: the defect-free sample breaks leaving a triangular core in which the cohesion "
    "is intact, in the experiment and in the simulation alike.",
    "defects": "Fig. 9: with the defect at 18, force–displacement curve, stiffness, threshold and "
    "fracture pattern agree very well with the experiments; defects at 12, 13 and 19 likewise.",
}
