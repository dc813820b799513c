<?xml version="1.0"?>
<package format="2">
  <name>sarcos_lower_body</name>
  <version>0.1.0</version>
  <description>URDF models of the Sarcos hydraulic humanoid's lower body (17 DoF) and a 25-DoF
    variant with arms, written by the drake-hid developers from published numbers (see README.md).</description>
  <maintainer email="drake-hid@example.invalid">drake-hid developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
