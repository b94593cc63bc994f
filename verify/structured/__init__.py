"""The Kronecker-structured route for thousands of agents."""
