"""The simulated rig: parametric parts, gel contact, slip, the force-controlled pull, Taxim images."""
