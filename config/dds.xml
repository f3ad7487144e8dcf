<?xml version="1.0" encoding="UTF-8"?>
<!-- Cyclone DDS for the POM node graph on one host: loopback only, unicast discovery, enough
     participant indices for a dozen processes, and settings for 1.5 MB RGB-D frames (large UDP
     messages, a bigger unacknowledged-data window and socket buffer). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <MaxMessageSize>65500B</MaxMessageSize>
      <!-- Retransmissions, which is how a late joiner gets the history of pom/object, in
           messages as large as the others (default 1456 B): 10,000 objects in 3.7 s
           instead of 7.3 s (tests/bench/bench_scale.sh). -->
      <MaxRexmitMessageSize>65500B</MaxRexmitMessageSize>
    </General>
    <Discovery>
      <!-- A killed node is noticed after 2 s instead of the default 10 s. -->
      <LeaseDuration>2 s</LeaseDuration>
      <Peers><Peer address="127.0.0.1"/></Peers>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>
    </Discovery>
    <Internal>
      <Watermarks><WhcHigh>8MB</WhcHigh></Watermarks>
      <SocketReceiveBufferSize min="8MB"/>
    </Internal>
  </Domain>
</CycloneDDS>
