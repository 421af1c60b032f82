# Preset 'paper': papermill parameters, one flat mapping (see README).
# Each key goes to every notebook whose parameters cell declares it.
