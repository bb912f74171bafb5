"""Jordan P-RNN that grounds basic and abstract action words (the paper's Neural Network Model)."""
