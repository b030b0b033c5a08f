"""Signal analyses (DFT response, THD) and the uncertain samples (Table 4, Latin hypercube)."""
