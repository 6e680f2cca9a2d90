"""peg-search: POMDP-guided active force-based search for robotic insertion, in MuJoCo + Pinocchio."""

__version__ = "0.1.0"
