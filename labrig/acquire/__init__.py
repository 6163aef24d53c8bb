"""labrig.acquire"""
