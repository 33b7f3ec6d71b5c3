"""The physics of the clot: material laws, contact, loads, the chain, stresses, risk."""
