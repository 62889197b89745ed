"""How the control core (loop, memories, their database sync) runs: in a thread or its own process."""
