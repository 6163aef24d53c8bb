"""labrig.track"""
