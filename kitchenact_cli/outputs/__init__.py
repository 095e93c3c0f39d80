"""What a run writes and shows: the results files, the results MCAP, the annotated video, the activity plot and the HTML report."""
