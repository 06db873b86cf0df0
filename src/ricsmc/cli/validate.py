"""``ricsmc validate LOG``: how far is a rig from the twin? (placeholder, filled below)"""
