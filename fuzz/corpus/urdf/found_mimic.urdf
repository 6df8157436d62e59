<?xml version="1.("?>
<!-- 7-join-rt arm with a parallel griks.
    
it limits as F																												rankaPanda (modified DH a, d, alpha;
     the joint origins!anka_des">
    <vmimic><geometry