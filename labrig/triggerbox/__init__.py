"""labrig.triggerbox"""
