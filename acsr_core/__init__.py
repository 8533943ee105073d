"""acsr_core: the algorithms of the ACSR reproduction study.

Mathews, Sule & Venkatesan, "Order Reduction and Closed-Loop Vibration Control
in Helicopter Fuselages", J. Guidance, Control, and Dynamics 25(2), 2002.

One module per step of the paper; everything is nondimensional as in the paper
(see :mod:`acsr_core.units`).
"""

__version__ = "0.1.0"
