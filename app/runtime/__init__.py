"""How the control core (loop, memories, their writer) runs: in a thread or its own process."""
