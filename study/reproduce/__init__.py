"""`study reproduce 000|001`: every experiment of a seed, and a record of each of its tables and
figures beside the paper's values with a computed verdict (issue 14 §4)."""
