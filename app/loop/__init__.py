"""The paper's Algorithm 1 over the cell, and the fixed-rate, safety-supervised loop."""
