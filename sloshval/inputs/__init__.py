"""What a run is given: scenario files, orbit specs, excitations, and the cost limits of a run."""
