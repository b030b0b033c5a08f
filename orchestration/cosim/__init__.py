"""The co-simulation layer: the master, the SSP reader, the artefact paths and provenance."""
