<?xml version="1.0"?><model><link name="a"/></model>
