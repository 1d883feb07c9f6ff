"""Pure control laws of the paper: NFTSM position and attitude loops, DOB-SMC rotor loop, allocation."""
