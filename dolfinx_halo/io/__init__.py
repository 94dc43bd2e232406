"""What a run writes and how it talks: the field series for ParaView (series),
PNG frames (frames), figures (plotting), checkpoints, plain files (JSON, CSV),
one run per folder (runfolder), stopping on signals (signals) and progress
lines (progress). Nothing here imports the model or the driver: they are handed
in as objects."""
