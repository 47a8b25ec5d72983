#!/usr/bin/env bash
# Create the SROS2 keystore of one graph's enclaves (one per node, /fost/<node>) from the policy
# shipped next to this script, and install the graph's governance document in it.
#
#   create_keystore.sh KEYSTORE [GRAPH]
#
# GRAPH: tracking (default; also the mass study), input_disturbance, output_disturbance, noise,
# all_stages (run_graph --all-stages). The policies are generated from the graph's plan
# (python -m fost_study.security DIR; a test keeps them equal). Needs a full ROS 2 install with
# sros2 (ros2 security) and openssl: the Fast DDS of the PyPI wheels has no DDS Security plugins.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
keystore=${1:?usage: create_keystore.sh KEYSTORE [GRAPH]}
graph=${2:-tracking}
policy="$here/policy.$graph.xml"
if [ ! -f "$policy" ]; then
    echo "create_keystore: no policy $policy" >&2
    exit 2
fi
if ! ros2 security --help >/dev/null 2>&1; then
    echo "create_keystore: 'ros2 security' (sros2) is not available: a full ROS 2 install is" \
         "needed; the PyPI wheels cannot enforce DDS Security" >&2
    exit 2
fi
# keystore (CAs), one enclave (key, certificate) per node and its signed permissions
ros2 security generate_artifacts -k "$keystore" -p "$policy"
# the graph's governance instead of the default one, signed by the keystore's permissions CA
cp "$here/governance.xml" "$keystore/enclaves/governance.xml"
openssl smime -sign -text -in "$keystore/enclaves/governance.xml" \
    -out "$keystore/enclaves/governance.p7s" \
    -signer "$keystore/public/permissions_ca.cert.pem" \
    -inkey "$keystore/private/permissions_ca.key.pem"
chmod -R go-rwx "$keystore/private"
find "$keystore/enclaves" -name key.pem -exec chmod 600 {} +
ros2 security list_enclaves "$keystore"
