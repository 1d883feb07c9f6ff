"""vfc: a MAVLink-speaking virtual flight controller flying the NFTSM / DOB-SMC quadrotor controller."""

__version__ = "0.1.0"
