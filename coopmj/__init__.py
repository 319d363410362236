"""coopmj: MuJoCo simulator for Dong & Farrell (2009) adaptive cooperative control."""

__version__ = "0.1.0"
