"""Results: the streamed result file (writer and reader), run directories read back, summaries, VTK."""
