//! How a command is shown to the user (in the plan's messages and in this crate's errors).

/// A command as it is shown to the user: plain words as they are, any other argument in
/// single quotes with control characters and non-ASCII escaped, so a carriage return or a
/// terminal escape in a scene cannot hide part of the command on the terminal that prints it.
#[must_use]
pub fn shown_command(command: &[String]) -> String {
    command
        .iter()
        .map(|arg| {
            let plain = !arg.is_empty()
                && arg
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c));
            if plain {
                arg.clone()
            } else {
                format!("'{}'", arg.escape_default())
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::shown_command;

    #[test]
    fn plain_words_stay_and_the_rest_is_quoted_and_escaped() {
        let command: Vec<String> = ["python3", "pi.py", "--kp=0.1", "", "a b", "x\r\u{1b}[2K"]
            .iter()
            .map(|s| (*s).to_owned())
            .collect();
        assert_eq!(
            shown_command(&command),
            "python3 pi.py --kp=0.1 '' 'a b' 'x\\r\\u{1b}[2K'"
        );
    }
}
