"""Deep PILCO (Gal et al. 2016; Gamboa Higuera et al. 2018)."""
