#!/usr/bin/env bash
# Makes the DDS Security files of the node graph (docs/security.md): a local CA, one identity
# (certificate + key) per node role, a signed governance document and one signed permissions
# document per role, which lets the role publish only its own topics (every authenticated role
# may read every topic). Installed as pom_make_certs.
#
#   make_certs.sh [DIR] [--if-missing] [--streams none|sign|encrypt] [--control none|sign|encrypt]
#
# DIR: default $POM_SECURITY_DIR, else ${XDG_CONFIG_HOME:-$HOME/.config}/pom/security.
# --if-missing: do nothing when DIR already holds a complete set made with the same options.
# --streams: protection of pom/frame, pom/detections, pom/observations (default sign);
# --control: protection of every other topic (default sign). "sign" authenticates every
# submessage (nobody can inject samples in a matched writer's name), "encrypt" also hides them.
# Layout: DIR/ca.pem, DIR/governance.p7s, DIR/<role>/{cert.pem,key.pem,permissions.p7s}.
set -euo pipefail
set -f  # topic patterns such as pom/_sertype_probe/* are words, not file globs

dir=""
if_missing=0
streams=sign
control=sign
while [ $# -gt 0 ]; do
  case "$1" in
    --if-missing) if_missing=1 ;;
    --streams) streams="${2:?--streams needs a value}"; shift ;;
    --control) control="${2:?--control needs a value}"; shift ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "make_certs: unknown option $1" >&2; exit 2 ;;
    *) dir="$1" ;;
  esac
  shift
done
kind() {
  case "$1" in
    none) echo NONE ;; sign) echo SIGN ;; encrypt) echo ENCRYPT ;;
    *) echo "make_certs: protection '$1' is not none, sign or encrypt" >&2; exit 2 ;;
  esac
}
streams_kind="$(kind "$streams")"
control_kind="$(kind "$control")"
if [ -z "$dir" ]; then
  dir="${POM_SECURITY_DIR:-${XDG_CONFIG_HOME:-${HOME:-.}/.config}/pom/security}"
fi
command -v openssl >/dev/null || { echo "make_certs: openssl is not installed" >&2; exit 1; }

# The private topics on which pom_record and pom_replay find a type's serializer (one zeroed
# sample, delivered inside the process: nodes/record/raw_dds.cpp).
PROBE="pom/_sertype_probe/*"
# The roles and the topics each may publish. A role is a node's name (its default --identity).
declare -A GRANTS=(
  [memory_owner]="pom/object pom/update_ack pom/frame_record pom/owner pom/health"
  [detector]="pom/detections pom/health"
  [lifting]="pom/observations pom/health"
  [reid]="pom/memory_update/reid pom/health"
  [relations]="pom/memory_update/relations pom/health"
  [vlm_state]="pom/memory_update/state pom/health"
  [tool_server]="pom/tool_reply pom/health"
  [replay]="pom/frame pom/narration pom/detections pom/observations pom/source pom/health $PROBE"
  [record]="pom/health $PROBE"
  [monitor]="pom/health"
  [view]="pom/health"
  [client]="pom/tool_request pom/health"
)
STREAM_TOPICS="pom/frame pom/detections pom/observations"
# Cyclone 0.10.2 refuses documents whose domain range goes beyond 230.
DOMAINS="<domains><id_range><min>0</min><max>230</max></id_range></domains>"

roles="$(printf '%s\n' "${!GRANTS[@]}" | sort | tr '\n' ' ')"
stamp="version=2 streams=$streams control=$control roles=$roles"
complete() {
  [ -f "$dir/ca.pem" ] && [ -f "$dir/ca_key.pem" ] && [ -f "$dir/governance.p7s" ] || return 1
  [ "$(cat "$dir/made_with" 2>/dev/null)" = "$stamp" ] || return 1
  for r in $roles; do
    for f in cert.pem key.pem permissions.p7s; do [ -f "$dir/$r/$f" ] || return 1; done
  done
}
if [ "$if_missing" = 1 ] && complete; then exit 0; fi

umask 077
mkdir -p "$dir"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
quiet() { "$@" >"$tmp/openssl.log" 2>&1 || { cat "$tmp/openssl.log" >&2; exit 1; }; }
sign() {  # sign IN.xml OUT.p7s: S/MIME signed by the CA (Cyclone needs the -text form)
  quiet openssl smime -sign -text -in "$1" -out "$2" -signer "$dir/ca.pem" \
    -inkey "$dir/ca_key.pem"
}

# The CA: kept when present (identities it signed stay valid), made otherwise.
if [ ! -f "$dir/ca.pem" ] || [ ! -f "$dir/ca_key.pem" ]; then
  quiet openssl ecparam -name prime256v1 -genkey -noout -out "$dir/ca_key.pem"
  quiet openssl req -x509 -new -key "$dir/ca_key.pem" -sha256 -days 3650 \
    -subj "/C=XX/O=POM/CN=POM graph CA" -out "$dir/ca.pem"
fi

# Governance: only authenticated participants join; every topic is write-protected (a writer
# needs a grant) and readable by any authenticated participant.
rule() {  # rule TOPIC KIND
  cat <<XML
      <topic_rule>
        <topic_expression>$1</topic_expression>
        <enable_discovery_protection>false</enable_discovery_protection>
        <enable_liveliness_protection>false</enable_liveliness_protection>
        <enable_read_access_control>false</enable_read_access_control>
        <enable_write_access_control>true</enable_write_access_control>
        <metadata_protection_kind>$2</metadata_protection_kind>
        <data_protection_kind>NONE</data_protection_kind>
      </topic_rule>
XML
}
{
  cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $DOMAINS
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>NONE</discovery_protection_kind>
      <liveliness_protection_kind>NONE</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
XML
  for t in $STREAM_TOPICS; do rule "$t" "$streams_kind"; done
  rule "*" "$control_kind"
  cat <<XML
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
} >"$tmp/governance.xml"
sign "$tmp/governance.xml" "$dir/governance.p7s"

not_before="$(date -u +%Y-%m-%dT%H:%M:%S -d '-1 day')"
not_after="$(date -u +%Y-%m-%dT%H:%M:%S -d '+3649 days')"
for r in $roles; do
  mkdir -p "$dir/$r"
  subject="/C=XX/O=POM/CN=$r"
  if [ ! -f "$dir/$r/key.pem" ] || [ ! -f "$dir/$r/cert.pem" ] ||
     ! openssl verify -CAfile "$dir/ca.pem" "$dir/$r/cert.pem" >/dev/null 2>&1; then
    quiet openssl ecparam -name prime256v1 -genkey -noout -out "$dir/$r/key.pem"
    quiet openssl req -new -key "$dir/$r/key.pem" -subj "$subject" -out "$tmp/$r.csr"
    quiet openssl x509 -req -in "$tmp/$r.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca_key.pem" \
      -set_serial "0x$(openssl rand -hex 8)" -sha256 -days 3650 -out "$dir/$r/cert.pem"
  fi
  {
    cat <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$r">
      <subject_name>CN=$r,O=POM,C=XX</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        $DOMAINS
        <publish><topics>
XML
    for t in ${GRANTS[$r]}; do echo "          <topic>$t</topic>"; done
    cat <<XML
        </topics></publish>
        <subscribe><topics><topic>*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  } >"$tmp/permissions.xml"
  sign "$tmp/permissions.xml" "$dir/$r/permissions.p7s"
done
echo "$stamp" >"$dir/made_with"
echo "make_certs: DDS Security files for $(echo $roles | wc -w) roles in $dir"
