"""labrig.sim"""
