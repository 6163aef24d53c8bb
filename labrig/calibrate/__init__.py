"""labrig.calibrate"""
