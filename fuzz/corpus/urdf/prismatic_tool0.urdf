<robot name="p"><link name="base"/>
<link name="a"><inertial><origin xyz="0.1 0 0" rpy="0.3 0.2 0.1"/><mass value="1"/><inertia ixx="0.1" ixy="0.01" ixz="0" iyy="0.1" iyz="0" izz="0.15"/></inertial></link>
<link name="b"><inertial><mass value="2"/><inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial></link>
<link name="tool0"/>
<joint name="j1" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0.6 0.8"/><dynamics damping="0.2" friction="0.1"/></joint>
<joint name="j2" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5" rpy="1 0 0"/><axis xyz="1 0 0"/><limit lower="-0.2" upper="0.3" effort="100" velocity="1"/></joint>
<joint name="t" type="fixed"><parent link="b"/><child link="tool0"/><origin xyz="0 0 0.1"/></joint>
</robot>
