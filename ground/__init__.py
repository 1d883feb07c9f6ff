"""Ground-station side of vfc: scripts and a small library that fly, disturb, record and analyse."""
