"""The person in the loop (prompts) and the labs' by-hand procedures, on any rig."""
