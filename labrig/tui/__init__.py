"""labrig.tui"""
