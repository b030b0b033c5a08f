"""ctypes views of the C mechanism models (the five-bar and the RRR arm), for tests and analyses."""
