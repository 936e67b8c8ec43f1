"""Signal encoder and signal-tagged physics-informed neural network (Supp. Disc. 7), PyTorch."""
