"""The liquid engine `shallow-water`: nonlinear shallow water in a rectangular tank (Clawpack's PyClaw), the tank
on the paper's rods or on a shake table (docs/liquid.md). It knows the liquid, the tank and the rods, never the
pendulum: m, l and theta0 only express its output in the paper's coordinates."""
