"""Control laws of the paper (core) and the controller node that hosts one of them."""
